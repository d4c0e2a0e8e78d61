"""Fixtures of the paper_figures tests: hand-made run directories of the imperfect-human study, a
``config.toml`` and a ``summary.json`` as the committed small files hold them."""

import json
from pathlib import Path

import pytest
import tomli_w


def write_run(d: Path, algo: str = "pvp", seed: int = 0, human: dict | None = None, success: float = 0.5,
              final: float | None = None, rate: float = 0.1, wall: float = 360.0, task: str = "minigrid-fourroom",
              steps: int = 2000, total: int | None = None, digest: str | None = None,
              timing: dict | None = None) -> Path:
    """Write one finished (or, with ``total`` < ``steps``, unfinished) run into ``d``; returns ``d``. ``timing``:
    extra summary keys (``cpu_time``, ``group_size``)."""
    d.mkdir(parents=True)
    config = {"task": task, "algo": algo, "steps": steps, "seed": seed, "human": {"kind": "simulated", **(human or {})}}
    (d / "config.toml").write_text(tomli_w.dumps(config))
    summary = {"algo": algo, "best_eval": {"success_rate": success, "selected_on": "val"},
               "final_eval": {"success_rate": success if final is None else final}, "intervention_rate": rate,
               "wall_time": wall, "total_steps": steps if total is None else total, "sha256": digest or str(d),
               **(timing or {})}
    (d / "summary.json").write_text(json.dumps(summary))
    return d


@pytest.fixture
def study_run():
    """:func:`write_run`: write a hand-made study run directory."""
    return write_run


@pytest.fixture(scope="session")
def quick_tier(tmp_path_factory):
    """``python -m paper_figures --quick``, once for the whole session: (its output directory, the run directories
    MetaDrive's Table 1 reported, every figure it saved by file name). The tests of one artefact's quick tier
    (MetaDrive's Table 1, the human sweep) read its files rather than train that tier a second time."""
    from analysis import plots
    from paper_figures import _common as c
    from paper_figures import metadrive_table1
    from paper_figures.__main__ import main

    out, runs = tmp_path_factory.mktemp("out"), tmp_path_factory.mktemp("runs")
    drawn: dict = {}
    reported: list[Path] = []
    save_figure, save, report = c.save_figure, plots._save, metadrive_table1.report

    def record(dirs, *args, **kwargs):  # the run directories Table 1's quick tier reports
        reported.extend(dirs)
        return report(dirs, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PVP_HITL_METADRIVE_OFFLINE", "1")  # physics only: no assets to fetch (a machine offline)
        mp.setattr(c, "save_figure", lambda fig, path: drawn.setdefault(path.name, fig) and save_figure(fig, path))
        mp.setattr(plots, "_save", lambda fig, path: drawn.setdefault(Path(path).name, fig) and save(fig, path))
        mp.setattr(metadrive_table1, "report", record)
        assert main(["--quick", "--out", str(out), "--runs-dir", str(runs)]) == 0
    return out, reported, drawn


@pytest.fixture(scope="session")
def metadrive_quick(quick_tier):
    """MetaDrive Table 1's quick tier, from :func:`quick_tier`: (the output directory, the run directories it
    trained and reported), three tiny real MetaDrive runs (PVP under both protocols, HG-DAgger under the authors'
    human). Other artefacts of the tier train MetaDrive runs of their own into the same runs directory."""
    out, reported, _ = quick_tier
    return out, reported


def clone_run(src: Path, d: Path, algo: str | None = None, seed: int | None = None, episodes: int = 20,
              summary: dict | None = None) -> Path:
    """A copy of the real run ``src`` in ``d``: its ``config.toml`` with ``algo``, ``seed`` and ``eval.episodes``
    changed, its ``summary.json`` with the keys of ``summary`` replaced (a fresh digest), its ``eval.csv``."""
    import shutil
    import tomllib

    d.mkdir(parents=True)
    cfg = tomllib.loads((src / "config.toml").read_text())
    cfg.update({k: v for k, v in (("algo", algo), ("seed", seed)) if v is not None})
    cfg["eval"]["episodes"] = episodes
    (d / "config.toml").write_text(tomli_w.dumps(cfg))
    s = {**json.loads((src / "summary.json").read_text()), **(summary or {}), "sha256": str(d)}
    (d / "summary.json").write_text(json.dumps(s))
    shutil.copy(src / "eval.csv", d / "eval.csv")
    return d


@pytest.fixture
def md_clone():
    """:func:`clone_run`: a hand-edited copy of a real tiny MetaDrive run."""
    return clone_run


def md_scores(test: float, val: float | None = None, final: float | None = None, rate: float = 0.2,
              steps: int = 60) -> dict:
    """The summary keys of the three successes (best-on-test ``test``, val-selected, final) and the human data."""
    def ev(x, **extra):
        return {"success_rate": x, "episodic_return": 10.0, "episodic_cost": 0.0, "route_completion": x, **extra}
    return {"final_eval": ev(test if final is None else final), "best_eval": ev(test if val is None else val, step=30),
            "best_on_test": ev(test, step=30, optimistic=True), "intervention_rate": rate,
            "human_steps": round(rate * steps)}


@pytest.fixture(scope="session")
def md_templates(metadrive_quick):
    """protocol -> the directory of the quick tier's real PVP run under it."""
    from paper_figures.metadrive_runs import read_study

    runs, _ = read_study(metadrive_quick[1])
    pvp = runs[runs.algo == "pvp"]
    return dict(zip(pvp.protocol, map(Path, pvp.dir), strict=True))


@pytest.fixture
def md_study(md_templates):
    """Build a study directory from ``[(protocol, algo, [(best-on-test, val-selected, human rate) per seed])]``,
    each run a hand-edited copy of a real quick-tier run (TD3's of the authors' one: its protocol is "none")."""
    def build(root: Path, cases: list) -> list[Path]:
        for protocol, algo, seeds in cases:
            src = md_templates["authors" if protocol == "none" else protocol]
            for seed, (test, val, rate) in enumerate(seeds):
                clone_run(src, root / f"{protocol}-{algo}-s{seed}", algo=algo, seed=seed,
                          summary=md_scores(test, val, rate=rate))
        return sorted(root.iterdir())
    return build


@pytest.fixture
def md_scores_of():
    """:func:`md_scores`."""
    return md_scores
