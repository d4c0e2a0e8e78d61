"""Table ``table:input-devices``: PVP (and, at the full budget, HACO, the paper's other row) with the
keyboard, gamepad and wheel profiles of :mod:`human_models.profiles` on highway, beside the paper's
MetaDrive numbers. Below the full budget HACO runs without a profile only (its row of ``table_methods``,
the same run), as the reference PVP is compared with: the CPU budget of the committed results.

A profile distorts the simulated expert's action as the device would (appendix E). Columns as in the
paper (human data usage with rate, total data, training crashes, test return, test cost, test success),
mean [95 % bootstrap CI] over seeds. Below them, MetaDrive at 40K (the paper's task and budget): without a
profile the committed Table 1 study's PVP and HACO runs per human protocol (issue 30) where there are any,
else the committed PVP bench runs; through the keyboard profile the PVP bench runs.
Writes ``table_devices.{csv,md,png,pdf}``.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from paper_figures import _common as c
from paper_figures import bench_runs, metadrive_runs
from paper_figures.paper_numbers import TABLE_DEVICES, TABLE_DEVICES_LABEL

TASK = "highway"
PROFILES = ("wheel", "gamepad", "keyboard")
SHOWN = (*PROFILES, "none")  # "none": the expert's action undistorted
ALGOS = ("haco", "pvp")


def _paper(profile: str, algo: str) -> dict[str, str]:
    p = TABLE_DEVICES.get((profile, algo))
    if p is None:
        return {k: "–" for k in ("paper: human data (rate)", "paper: total data", "paper: safety cost",
                                 "paper: return", "paper: cost", "paper: success")}
    return {"paper: human data (rate)": f"{p['human_data'] / 1000:.1f}K ({p['rate']:.2f})",
            "paper: total data": f"{p['total_data'] / 1000:.0f}K", "paper: safety cost": f"{p['safety_cost']:g}",
            "paper: return": f"{p['return']:g}", "paper: cost": f"{p['cost']:g}", "paper: success": f"{p['success']:g}"}


def rows_and_verdicts(metrics: pd.DataFrame, budget: str) -> tuple[list[dict[str, str]], list[str]]:
    """Table rows per (device, algo) and the per-device ordering of PVP against HACO."""
    rows, verdicts = [], []
    for profile in SHOWN:
        for algo in ALGOS:
            g = metrics[(metrics.profile == profile) & (metrics.algo == algo)]
            if g.empty:
                continue
            ci = c.bootstrap_ci
            rows.append({"device": profile, "method": algo, "budget": budget, "seeds": str(len(g)),
                         "human data (rate)": f"{c.fmt_ci(*ci(g.human_data_usage), 0)} "
                                              f"({g.intervention_rate.mean():.2f})",
                         "total data": f"{g.total_data_usage.mean():.0f}",
                         "training crashes": c.fmt_ci(*ci(g.crash_events), 1),
                         "test return": c.fmt_ci(*ci(g.test_episodic_return), 1),
                         "test cost": c.fmt_ci(*ci(g.test_episodic_cost)),
                         "test success": c.fmt_ci(*ci(g.test_success_rate)), **_paper(profile, algo)})
        pvp = metrics[(metrics.profile == profile) & (metrics.algo == "pvp")]
        haco = metrics[(metrics.profile == profile) & (metrics.algo == "haco")]
        if haco.empty:
            haco = metrics[(metrics.profile == "none") & (metrics.algo == "haco")]
        if len(pvp) and len(haco):
            order = c.compare(pvp.test_success_rate, haco.test_success_rate)
            human = c.compare(pvp.human_data_usage, haco.human_data_usage, higher_is_better=False)
            ref = "" if (metrics[(metrics.profile == profile) & (metrics.algo == "haco")]).size else " (no profile)"
            verdicts.append(f"{profile}: PVP success {pvp.test_success_rate.mean():.2f} vs HACO "
                            f"{haco.test_success_rate.mean():.2f}{ref} ({order}); PVP human data {human}; paper: PVP "
                            f"better on every device -> " + ("reproduces" if order == "better" else "does not"))
    return rows, verdicts


#: the committed MetaDrive PVP bench runs shown per device: the v2 teacher undistorted and through the keyboard
BENCH_DEVICES = {"none": "idm-guard v2", "keyboard": "idm-guard v2, keyboard"}


def bench_rows(study: pd.DataFrame | None = None) -> tuple[list[dict[str, str]], list[str]]:
    """MetaDrive's 40K rows per device and their notes: without a profile, the committed Table 1 study's PVP and
    HACO runs per human protocol (``study``, default :func:`paper_figures.metadrive_runs.table1_rows`), with PVP's
    ordering against HACO, where it has any, else the committed PVP bench runs; on the keyboard the bench runs
    (the study has no device profile; no HACO at 40K there, so no ordering)."""
    study = metadrive_runs.table1_rows() if study is None else study
    rows, notes = [], []
    for protocol in ("authors", "idm-guard"):
        g = study[(study.protocol == protocol) & study.algo.isin(ALGOS)] if len(study) else study
        if g.empty:
            continue
        found, verdicts = rows_and_verdicts(g.assign(profile="none"), "40000 steps (study, metadrive)")
        rows += [{**row, "method": f"{row['method']} (metadrive study, {protocol} human)"} for row in found]
        notes += [f"metadrive study, {protocol} human: {v}" for v in verdicts] or [
            f"metadrive study, {protocol} human: {', '.join(g.run)}; PVP and HACO not both run, so no ordering"]
    bench = bench_runs.bench_metadrive_rows()
    for profile, teacher in BENCH_DEVICES.items():
        g = bench[bench.teacher == teacher] if len(bench) else bench
        if g.empty or (profile == "none" and rows):  # the study's rows replace the bench's without a profile
            continue
        g = g.assign(profile=profile, algo="pvp")
        (row,), _ = rows_and_verdicts(g, "40000 steps (bench, metadrive)")
        rows.append({**row, "method": "pvp (metadrive bench)"})
        notes.append(f"metadrive bench, {profile}: {', '.join(g.run)} (test success "
                     f"{', '.join(f'{v:.2f}' for v in g.test_success_rate)}); no HACO at 40K, so no ordering")
    return rows, notes


TITLE = f"Simulated input devices on {TASK}: test success per device profile"


def _plot(metrics: pd.DataFrame, out: Path) -> list[Path]:
    fig = c.new_figure((6.0, 3.9))
    ax = fig.subplots()
    width = 0.38
    c.bar_panel(ax, [(i + (k - 0.5) * width, metrics[(metrics.profile == profile) & (metrics.algo == algo)]
                      .test_success_rate, ["tab:gray", "tab:red"][k], algo if profile == "none" else None)
                     for k, algo in enumerate(ALGOS) for i, profile in enumerate(SHOWN)], rate=True, width=width)
    ax.set_xticks(range(len(SHOWN)), [f"{p} (undistorted)" if p == "none" else p for p in SHOWN])
    ax.set(ylabel="test success", title=TITLE)
    ax.title.set_fontsize(9)
    ax.legend(title="bars: mean over seeds; error bars: 95 % bootstrap CI", title_fontsize=7, fontsize=7)
    return c.save_figure(fig, out / "table_devices.png")


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Run HACO and PVP with each device profile on highway; write the table beside the paper's."""
    level = c.tier(quick, full)
    algos = ALGOS if level == "full" else ("pvp",)
    frame = c.run_grid(TASK, algos, level, runs_dir, axes={"human.profile": list(PROFILES)})
    if level != "full":
        frame = pd.concat([frame, c.run_grid(TASK, ("haco", "pvp"), level, runs_dir)], ignore_index=True)
    notes = [f"{a} s{s} failed: {e}" for a, s, e, st in
             zip(frame.algo, frame.seed, frame.error, frame.status, strict=True) if st != "done"]
    metrics = c.per_run_metrics(c.done_dirs(frame))
    metrics["profile"] = metrics["profile"].replace("", "none")
    rows, verdicts = rows_and_verdicts(metrics, c.budget_text(TASK, level))
    extra, bench_notes = bench_rows()
    notes += verdicts + bench_notes + ["better/worse: disjoint 95 % bootstrap CIs; tied: overlapping",
                         "paper: MetaDrive, real humans on real devices; ours: highway, the simulated expert "
                         "through each device profile", f"commit {c.commit()}"]
    notes.append(f"the paper's table {TABLE_DEVICES_LABEL}")
    return (c.write_outputs(out, "table_devices", pd.DataFrame(rows + extra), f"{TITLE} ({level} budget)", notes)
            + _plot(metrics, out))
