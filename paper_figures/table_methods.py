"""Table ``tab:comparing-hl-methods``: every method we offer, the paper's columns, beside the paper's
MetaDrive-Keyboard numbers.

Highway: SAC, PPO, TD3, SAC-Lag (no human), BC, HG-DAgger, IWR, HACO, PVP w/o TD, PVP w/ reward, PVP
and the expert alone ("Human Demo."). MetaDrive: PVP, TD3, HACO, IWR, HG-DAgger and the expert at the
tier's budget, plus MetaDrive's 40K rows: the committed runs of the Table 1 study (issue 30,
``paper_figures/results/metadrive_table1/runs``, per human protocol and method) where there are any, else the
committed 40K-step PVP bench runs (read from ``bench/results``). Every row of the
tier is at the same step budget (the paper gives the RL rows 1M steps, 25x the human-in-the-loop ones: not
affordable here). Below them, the committed highway learning-benchmark runs at highway's real budget
(``bench/results/learning``: PVP, TD3, HG-DAgger, IWR and HACO at 30K, TD3 at 300K), with their own verdicts.
Columns: human data usage (rate), total data usage, total training safety cost as crash events (onsets of
cost), test episodic return, test episodic cost, test success, each mean [95 % bootstrap CI] over seeds.
Writes ``table_methods.{csv,md}`` and ``table_methods.{png,pdf}``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from paper_figures import _common as c
from paper_figures import bench_runs, metadrive_runs
from paper_figures.paper_numbers import TABLE_METHODS, TABLE_METHODS_LABEL

HIGHWAY = ("sac", "ppo", "td3", "sac-lag", "bc", "hg-dagger", "iwr", "haco", "pvp-no-td", "pvp-reward", "pvp",
           "expert")
METADRIVE = ("td3", "hg-dagger", "iwr", "haco", "pvp", "expert")
HUMAN = ("bc", "hg-dagger", "iwr", "haco", "pvp-no-td", "pvp-reward", "pvp", "pvp-released", "expert")
COLUMNS = ("Human Data Usage (rate)", "Total Data Usage", "Total Safety Cost (crashes)", "Test Episodic Return",
           "Test Episodic Safety Cost", "Test Success Rate")


def _ci(x: Sequence[float], digits: int = 2) -> str:
    return c.fmt_ci(*c.bootstrap_ci(x), digits=digits)


def _k(x: float | None) -> str:
    return "–" if x is None else f"{x / 1000:.1f}K" if x >= 1000 else f"{x:g}"


def _paper(algo: str) -> dict[str, str]:
    p = TABLE_METHODS.get(algo)
    if p is None:
        return {f"paper: {col}": "–" for col in COLUMNS}
    human = _k(p["human_data"]) + (f" ({p['rate']:.2f})" if p.get("rate") is not None else "")
    return dict(zip((f"paper: {col}" for col in COLUMNS),
                    (human, _k(p["total_data"]), _k(p["safety_cost"]), f"{p['return']:g}", f"{p['cost']:g}",
                     f"{p['success']:g}"), strict=True))


def table_rows(metrics: pd.DataFrame, task: str, algos: Sequence[str], budget: str) -> list[dict[str, str]]:
    """One row per algo of ``metrics`` (per-run Table-1 metrics), ours then the paper's columns."""
    rows = []
    for algo in algos:
        g = metrics[metrics.algo == algo]
        if g.empty:
            continue
        human = "–" if algo.split(" ")[0] not in HUMAN else (f"{_ci(g.human_data_usage, 0)} "
                                               f"({g.intervention_rate.mean():.2f})")
        rows.append({"task": task, "method": algo, "budget": budget, "seeds": str(len(g)), COLUMNS[0]: human,
                     COLUMNS[1]: f"{g.total_data_usage.mean():.0f}", COLUMNS[2]: _ci(g.crash_events, 1),
                     COLUMNS[3]: _ci(g.test_episodic_return, 1), COLUMNS[4]: _ci(g.test_episodic_cost),
                     COLUMNS[5]: _ci(g.test_success_rate), **_paper(algo.split(" ")[0])})
    return rows


def verdicts(metrics: pd.DataFrame, task: str, pvp: str = "pvp", shown: str = "PVP") -> list[str]:
    """PVP's (the rows ``algo == pvp``) success against each other row, its human data against the HL rows
    (the expert aside), its crashes against the RL rows; a row's method is its label's first word."""
    ours = metrics[metrics.algo == pvp]
    if ours.empty:
        return [f"{task}: no finished PVP run"]
    out = []
    for algo, g in metrics[metrics.algo != pvp].groupby("algo", sort=False):
        method = str(algo).split()[0]
        parts = [f"success {c.compare(ours.test_success_rate, g.test_success_rate)}"]
        if method in HUMAN and method != "expert":
            parts.append(f"human data {c.compare(ours.human_data_usage, g.human_data_usage, False)}")
        if method not in HUMAN:
            parts.append(f"training crashes {c.compare(ours.crash_events, g.crash_events, False)}")
        out.append(f"{task}: {shown} vs {algo}: " + ", ".join(parts))
    return out


def bench_verdicts(bench: pd.DataFrame, task: str, pvp_label: str) -> list[str]:
    """:func:`verdicts` of PVP's committed bench runs against every other bench row of ``task`` (none without
    PVP's)."""
    return verdicts(bench, f"{task} (bench)", pvp_label, pvp_label) if (bench.algo == pvp_label).any() else []


def metadrive_40k(study: pd.DataFrame | None = None) -> tuple[list[dict[str, str]], list[str]]:
    """MetaDrive's 40K rows and their notes: the committed Table 1 study's runs (``study``, default
    :func:`paper_figures.metadrive_runs.table1_rows`) per protocol and method where it has any, with
    :func:`verdicts` of PVP under the authors' human; else the committed 40K PVP bench runs."""
    study = metadrive_runs.table1_rows() if study is None else study
    if not study.empty:
        ours = study.label[(study.protocol == "authors") & (study.algo == "pvp")]
        pvp = ours.iloc[0] if len(ours) else metadrive_runs.label("authors", "pvp", 40_000)
        study = study.assign(task="metadrive", algo=study.label)
        rows = [row for name, g in study.groupby("label", sort=False)
                for row in table_rows(g, "metadrive", [name], f"{g.steps.iloc[0]} steps (study)")]
        authors = study[study.protocol.isin(["authors", "none"])]
        return rows, [f"metadrive rows '(study ...)': {len(study)} committed runs of "
                      "paper_figures/studies/metadrive_table1.py (paper_figures/results/metadrive_table1/runs; "
                      "final checkpoint; the val-selected and best-on-test ones in metadrive_table1.md)",
                      *verdicts(authors, "metadrive (study, authors human)", pvp, pvp)]
    bench = bench_runs.bench_metadrive_rows()
    if bench.empty:
        return [], []
    bench["task"] = "metadrive"
    bench["algo"] = [f"pvp (bench 40K, teacher {t})" for t in bench.teacher]
    rows = [row for algo in dict.fromkeys(bench.algo)
            for row in table_rows(bench[bench.algo == algo], "metadrive", [algo], "40000 steps (bench)")]
    return rows, [f"metadrive row '{a}': {s}" for a, s in zip(bench.algo, bench.source, strict=True)]


TITLE = "Test success and training crashes per method"


def _plot(metrics: pd.DataFrame, out: Path) -> list[Path]:
    tasks = list(dict.fromkeys(metrics.task))
    fig = c.new_figure((5.0 * len(tasks), 6.2))
    axes = fig.subplots(2, len(tasks), squeeze=False)
    for j, task in enumerate(tasks):
        g = metrics[metrics.task == task]
        algos = [a for a in (HIGHWAY if task == "highway" else METADRIVE) if a in set(g.algo)]
        for row, (col, label) in enumerate((("test_success_rate", "test success"),
                                            ("crash_events", "training crashes (events)"))):
            ax = axes[row][j]
            c.bar_panel(ax, [(i, g[g.algo == algo][col], "tab:red" if algo.startswith("pvp") else "tab:gray", None)
                             for i, algo in enumerate(algos)], rate=row == 0)
            ax.set_xticks(range(len(algos)), algos, rotation=60, ha="right", fontsize=7)
            ax.set(title=task, ylabel=label)
    c.title(fig, TITLE, f"bars: mean over seeds; error bars: {c.BAND}; dots: seeds")
    return c.save_figure(fig, out / "table_methods.png")


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Run every method on highway and MetaDrive; write the table beside the paper's and its plot."""
    level = c.tier(quick, full)
    frames, notes = [], []
    for task, algos in (("highway", HIGHWAY), ("metadrive", METADRIVE if level != "quick" else ("pvp", "expert"))):
        frame = c.run_grid(task, algos, level, runs_dir)
        notes += [f"{task} {a} s{s} failed: {e}" for a, s, e, st in
                  zip(frame.algo, frame.seed, frame.error, frame.status, strict=True) if st != "done"]
        frames.append(c.per_run_metrics(c.done_dirs(frame)))
    metrics = pd.concat(frames, ignore_index=True)
    bench_hw = bench_runs.bench_highway_rows()
    md_rows, md_notes = metadrive_40k()
    notes += md_notes
    rows = table_rows(metrics[metrics.task == "highway"], "highway", HIGHWAY, c.budget_text("highway", level))
    if not bench_hw.empty:
        bench_hw["algo"] = bench_hw["label"]
        for label in dict.fromkeys(bench_hw.label):
            budget = f"{label.split()[-1]} steps (bench)"
            rows += table_rows(bench_hw[bench_hw.algo == label], "highway", [label], budget)
        notes += [f"highway row '{a}' s{s}: {src}" for a, s, src in
                  zip(bench_hw.algo, bench_hw.seed, bench_hw.source, strict=True)]
        notes += bench_verdicts(bench_hw, "highway", "pvp bench 30K")
    rows += table_rows(metrics[metrics.task == "metadrive"], "metadrive", METADRIVE, c.budget_text("metadrive", level))
    rows += md_rows
    if level == "quick":
        rows.append({"task": "metadrive", "method": "td3, hg-dagger, iwr, haco", "budget": "not run in quick mode"})
    for task in ("highway", "metadrive"):
        notes += verdicts(metrics[metrics.task == task], task)
    notes += ["better/worse: the 95 % bootstrap CIs of the two means are disjoint; tied: they overlap",
              "every row at the same step budget (the paper: RL rows 1M steps, HL rows ~40K): the RL rows are "
              "not comparable in budget", "paper columns: MetaDrive-Keyboard, real humans (ours: simulated "
              "human, perfect: epsilon = kappa = 0)", f"commit {c.commit()}"]
    table = pd.DataFrame(rows)
    metrics.drop(columns=["mismatches"], errors="ignore").to_csv(out / "table_methods_runs.csv", index=False)
    notes.append(f"the paper's table {TABLE_METHODS_LABEL}")
    return (c.write_outputs(out, "table_methods", table, f"Methods compared: the paper's columns, ours beside "
                            f"the paper's ({level} budget)", notes)
            + _plot(metrics, out) + [out / "table_methods_runs.csv"])
