"""``pvp-hitl bound DIR [DIR ...]``: the table, the JSON it writes, and its exit status."""

from __future__ import annotations

import io
import json

from analysis import cli
from analysis.bound import check
from analysis.cli import bound_main, write_json_atomic
from tests.analysis.analysis_logs import merged_config, simulate_human, write_run

REQUIRED = ("S", "W", "psi", "kappa_hat", "epsilon_hat", "kappa_eff", "bound_measured", "bound_params", "gamma")
TOP = ("tight", "stated", "conditional", "failed", "effective", "identities", "discounted", "uniform", "epsilon",
       "kappa", "delay", "horizon", "intervals")


def _run(tmp_path, name, **human):
    df = simulate_human(n_episodes=40, horizon=25, p_violate=0.3, seed=len(name), **human)
    cfg = merged_config(human={k: v for k, v in human.items()}, learner={"gamma": 0.95})
    return write_run(tmp_path / name, df, config=cfg)


def test_bound_main_writes_json_with_the_required_keys(tmp_path):
    a = _run(tmp_path, "run_a", epsilon=0.1, kappa=0.1)
    b = _run(tmp_path, "run_bb", epsilon=0.0, kappa=0.0, delay=2)
    out, err = io.StringIO(), io.StringIO()
    assert bound_main([str(a), str(b)], stdout=out, stderr=err) == 0, err.getvalue()
    lines = out.getvalue().strip().splitlines()
    assert len(lines) == 4 and lines[0].split()[0] == "run"
    head = lines[0].split()
    assert head[7:9] == ["tight", "at"] and {"stated", "kap_cond", "eps_ctrl", "H"} <= set(head)
    assert lines[1].startswith("run_a") and lines[2].startswith("run_bb")
    # the level and side of the verdicts and intervals are printed with them
    assert lines[3].startswith("#") and "at most 0.01 per side" in lines[3] and "one-sided 0.99" in lines[3]
    for d in (a, b):
        data = json.loads((d / "bound.json").read_text())
        assert "tight" in data["note"]
        assert data["gamma"] == 0.95 and data["confidence"] == 0.99
        assert set(TOP) <= set(data)
        for w in ("discounted", "uniform"):
            assert set(REQUIRED) <= set(data[w])
            assert set(data[w]["S"]) == {"value", "low", "high"}
        assert sorted(p.name for p in d.iterdir()) == ["bound.json", "config.toml", "steps.csv"]
    data = json.loads((b / "bound.json").read_text())
    assert data["delay"] == 2 and data["tight"]["verdict"] == "violated"  # delay with kappa = 0
    assert data["tight"]["attributed_to"] == "kappa" and " violated " in lines[2]
    assert lines[2].split()[7:9] == ["violated", str(data["tight"]["decided_at"])]
    assert data["horizon"] == 25 and "kappa_conditional" in data["failed"]
    assert json.loads((a / "bound.json").read_text())["tight"]["verdict"] != "violated"


def test_bound_main_options_and_errors(tmp_path):
    a = _run(tmp_path, "a", epsilon=0.0, kappa=0.0, delay=3)
    out, err = io.StringIO(), io.StringIO()
    assert bound_main([str(a), "--no-write", "--gamma", "0.9"], stdout=out, stderr=err) == 0
    assert not (a / "bound.json").exists()
    assert bound_main([str(a), "--no-write", "--strict"], stdout=out, stderr=err) == 1  # delay 3 at kappa 0
    # the same run checked with the kappa_eff it shows is not violated: --strict passes
    assert bound_main([str(a), "--no-write", "--strict", "--kappa", "0.9"], stdout=out, stderr=err) == 0
    # a missing directory is reported, the others are still checked
    err = io.StringIO()
    assert bound_main([str(tmp_path / "missing"), str(a)], stdout=io.StringIO(), stderr=err) == 2
    assert "missing" in err.getvalue() and (a / "bound.json").exists()
    err = io.StringIO()
    assert bound_main([str(a), "--gamma", "1.0"], stdout=io.StringIO(), stderr=err) == 2
    assert "gamma" in err.getvalue()
    assert bound_main([], stdout=io.StringIO(), stderr=io.StringIO()) == 2
    assert bound_main([str(a), "--horizon", "40"], stdout=io.StringIO(), stderr=io.StringIO()) == 0
    assert json.loads((a / "bound.json").read_text())["horizon"] == 40
    err = io.StringIO()
    assert bound_main([str(a), "--horizon", "3"], stdout=io.StringIO(), stderr=err) == 2
    assert "horizon 3 is shorter than an episode" in err.getvalue()


def test_strict_fails_on_the_tight_verdict_only(tmp_path, monkeypatch):
    a = _run(tmp_path, "a", epsilon=0.1, kappa=0.1)
    rep = check(a)
    rep.tight.verdict, rep.stated.verdict = "holds", "violated"
    monkeypatch.setattr(cli, "check", lambda *args, **kw: rep)
    assert bound_main([str(a), "--no-write", "--strict"], stdout=io.StringIO(), stderr=io.StringIO()) == 0
    rep.tight.verdict = "violated"
    assert bound_main([str(a), "--no-write", "--strict"], stdout=io.StringIO(), stderr=io.StringIO()) == 1


def test_write_json_atomic_replaces_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "x.json"
    write_json_atomic(p, {"a": 1})
    write_json_atomic(p, {"a": 2})
    assert json.loads(p.read_text()) == {"a": 2}
    try:
        write_json_atomic(p, {"a": float("nan")})
    except ValueError:
        pass
    else:  # pragma: no cover
        raise AssertionError("NaN must not be written as JSON")
    assert json.loads(p.read_text()) == {"a": 2}
    assert [q.name for q in tmp_path.iterdir()] == ["x.json"]


# -- runs whose files differ from what they recorded -----------------------------------------------------
def _sealed(tmp_path, name="sealed", **human):
    import json

    from runlog.manifest import seal

    d = _run(tmp_path, name, **({"epsilon": 0.1, "kappa": 0.1} | human))
    (d / "summary.json").write_text(json.dumps(seal({"total_steps": sum(1 for _ in open(d / "steps.csv")) - 1}, d)))
    return d


def _bound(*argv, **kw):
    out, err = io.StringIO(), io.StringIO()
    status = bound_main([str(a) for a in argv], stdout=out, stderr=err, **kw)
    return status, out.getvalue(), err.getvalue()


def test_bound_refuses_edited_intervene_rows_of_a_sealed_run_unless_allowed(tmp_path):
    import pandas as pd

    d = _sealed(tmp_path)
    status, out, err = _bound(d, "--no-write")
    assert status == 0 and err == ""
    steps = pd.read_csv(d / "steps.csv")
    same = steps.index[(steps.intervene == 1) & (steps.violation_novice == steps.violation_human)][:40]
    steps.loc[same, "intervene"] = 0
    steps.to_csv(d / "steps.csv", index=False)
    status, out, err = _bound(d, "--no-write")
    assert status == 2 and out == "" and err.count("\n") == 1
    assert f"{d / 'steps.csv'} differs from what the run wrote" in err
    status, out, err = _bound(d, "--allow-edited")
    assert status == 0 and "warning:" in err and "--allow-edited" in err and out.splitlines()[1].startswith("sealed")
    assert json.loads((d / "bound.json").read_text())["notes"][0].endswith("(going on: --allow-edited)")


def test_bound_refuses_an_edited_kappa_in_config_toml(tmp_path):
    d = _sealed(tmp_path)
    (d / "config.toml").write_text((d / "config.toml").read_text().replace("kappa = 0.1", "kappa = 0.9"))
    status, _, err = _bound(d, "--no-write")
    assert status == 2 and f"{d / 'config.toml'} differs from what the run wrote" in err


def test_bound_of_a_cut_log_without_summary_is_refused_against_the_checkpoint_record(tmp_path):
    from runlog.manifest import prefix_digest

    d = _run(tmp_path, "killed", epsilon=0.1, kappa=0.1)
    rows = sum(1 for _ in open(d / "steps.csv")) - 1
    record = {"source": str(d / "checkpoint.pt"), "steps.csv": {"rows": rows, "sha256": prefix_digest(d / "steps.csv",
                                                                                                        rows)[1]}}
    lines = (d / "steps.csv").read_text().splitlines(keepends=True)
    (d / "steps.csv").write_text("".join(lines[:301]))
    status, _, err = _bound(d, "--no-write", checkpoint_record=lambda p: record)
    assert status == 2 and f"holds 300 rows but {d / 'checkpoint.pt'} holds {rows} steps: the log was cut" in err


def test_bound_of_a_run_without_any_record_warns_in_one_line(tmp_path):
    d = _run(tmp_path, "handmade", epsilon=0.1, kappa=0.1)
    status, out, err = _bound(d, "--no-write")
    assert status == 0 and err.count("\n") == 1 and "warning:" in err and "cannot be verified" in err


def test_bound_on_a_read_only_run_is_one_line_and_still_prints_the_row(tmp_path, monkeypatch):
    import errno

    import analysis.cli

    d = _run(tmp_path, "ro", epsilon=0.1, kappa=0.1)

    def read_only(path, obj):
        raise OSError(errno.EROFS, "Read-only file system", str(path))

    monkeypatch.setattr(analysis.cli, "write_json_atomic", read_only)
    status, out, err = _bound(d)
    lines = [line for line in err.splitlines() if "warning" not in line]
    assert status == 2 and out.splitlines()[1].startswith("ro")
    assert lines == [f"pvp-hitl bound: {d}: cannot write bound.json: EROFS: Read-only file system "
                     f"({d / 'bound.json'}) (--no-write checks a run without writing it)"]
