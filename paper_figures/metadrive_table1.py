"""MetaDrive's Table 1 at 40K under two human protocols (issue 30), beside the paper's Table 1.

Reads the study's finished runs (the standard and full tiers: those committed under
``paper_figures/results/metadrive_table1/runs/``, or ``--runs-dir``, e.g. a study directory being written;
nothing is trained), planned by ``paper_figures/studies/metadrive_table1.py``, groups them by protocol
(the authors' simulated human, ``idm-guard``, no human for TD3) and method (:mod:`paper_figures.metadrive_runs`)
and writes ``metadrive_table1.{md,csv,png,pdf}``: per row the seeds; the test success of the final, the
val-selected and the best-on-test checkpoint (the paper's statistic, optimistic: selected on the test
scenes), each with its 95 % interval; human steps and rate; cost steps (Table 1's "total safety cost")
and crash events (onsets); wall and CPU hours per run and what the files allow about a snapshot
evaluation's cost; the paper's row beside. Two verdicts that can come out "no":

* the goal (:func:`goal_verdicts`): PVP (either loss) at or above 0.857 by the paper's statistic with at
  most 0.37 human data under at least one protocol, and at least 0.75 val-selected;
* the paper's ordering under the authors' protocol (:func:`order_verdicts`): PVP above HACO, IWR,
  HG-DAgger and TD3 in test success, and the lowest human data: "reproduces" / "does not" / "undecided"
  (disjoint intervals decide), "not run" while a row is missing.

``--quick`` (CI) trains a tiny study itself: MetaDrive, 60 steps, PVP under both protocols and HG-DAgger
under the authors', a snapshot every 30 steps on 1 scene per split.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.seeds import SUCCESS_INTERVAL
from paper_figures import _common as c
from paper_figures import metadrive_runs as mr
from paper_figures.human_settings import run_dirs
from paper_figures.paper_numbers import TABLE_METHODS, TABLE_METHODS_LABEL
from paper_figures.studies.metadrive_table1 import ABLATION, PROTOCOLS
from runlog.atomic import write_text

NAME = "metadrive_table1"
LABELS = {"pvp": "PVP", "pvp-released": "PVP-released", "haco": "HACO", "hg-dagger": "HG-DAgger", "iwr": "IWR",
          "bc": "BC", "td3": "TD3"}
PVPS = ("pvp", "pvp-released")
BASELINES = ("haco", "iwr", "hg-dagger", "td3")  # the paper's ordering; TD3 without a human
#: the goal of issue 30: (column, threshold, at least?)
GOAL = (("best_on_test", 0.857, True), ("human_rate", 0.37, False), ("val_selected", 0.75, True))
QUICK = {"authors": ("pvp", "hg-dagger"), "idm-guard": ("pvp",)}
QUICK_BASE = {"eval": {"every": 30, "episodes": 1}}


def _ci(row: pd.Series, col: str, digits: int = 2) -> str:
    return c.fmt_ci(row[f"{col}_mean"], row[f"{col}_low"], row[f"{col}_high"], digits)


def _row(table: pd.DataFrame, protocol: str, algo: str) -> pd.Series | None:
    g = table[(table.protocol == protocol) & (table.algo == algo) & (table.n > 0)]
    return g.iloc[0] if len(g) else None


def goal_verdicts(table: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """Per PVP row of the two human protocols: the goal's three conditions by the means, "yes" / "no" (or
    "not run"), and whether the intervals agree ("clear") or straddle a threshold (a human rate of one seed has
    no interval: never clear); and the overall verdict:
    "yes" if one row reaches it, "no" if none of the rows run does, "not run" without a PVP row."""
    rows = []
    for protocol in ("authors", "idm-guard", *ABLATION):
        for algo in PVPS:
            r = _row(table, protocol, algo)
            if r is None and protocol in ABLATION:  # the ablation runs PVP only
                continue
            if r is None:
                rows.append({"protocol": protocol, "method": LABELS[algo], "seeds": 0, "goal": "not run"})
                continue
            met, clear = [], []
            for col, threshold, at_least in GOAL:
                ok = r[f"{col}_mean"] >= threshold if at_least else r[f"{col}_mean"] <= threshold
                sure = (r[f"{col}_low"] >= threshold if at_least else r[f"{col}_high"] <= threshold) if ok else \
                    (r[f"{col}_high"] < threshold if at_least else r[f"{col}_low"] > threshold)
                met.append(bool(ok))
                clear.append(bool(sure) and (col in mr.SUCCESS or r.n >= 2))  # one seed: no spread over seeds
            reached = all(met)
            # a "yes" is clear when every interval is on the right side; a "no" when one failed condition's is
            sure = all(clear) if reached else any(s for m, s in zip(met, clear, strict=True) if not m)
            rows.append({"protocol": protocol, "method": LABELS[algo], "seeds": int(r.n),
                         "best-on-test (≥ 0.857)": _ci(r, "best_on_test"), "human rate (≤ 0.37)": _ci(r, "human_rate"),
                         "val-selected (≥ 0.75)": _ci(r, "val_selected"), "goal": "yes" if reached else "no",
                         "by the intervals": "clear" if sure else "within the intervals"})
    frame = pd.DataFrame(rows)
    run = frame[frame.goal != "not run"]
    overall = "not run" if run.empty else "yes" if (run.goal == "yes").any() else "no"
    return frame, overall


def _side(a: pd.Series, b: pd.Series, col: str) -> str:
    """"above" / "below" when the two rows' intervals of ``col`` are disjoint, else "overlap"; "n < 2" when a
    side has fewer than two seeds (no spread over seeds to compare)."""
    if min(a.n, b.n) < 2:
        return "n < 2"
    if a[f"{col}_low"] > b[f"{col}_high"]:
        return "above"
    if a[f"{col}_high"] < b[f"{col}_low"]:
        return "below"
    return "overlap"


def order_verdicts(table: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """The paper's ordering under the authors' protocol, per PVP loss and success statistic (best-on-test, the
    paper's; val-selected, the fair one): PVP against each of :data:`BASELINES` in success and, for those with
    a human, in human rate. The verdict of a line: "does not" when one comparison is decided against PVP,
    else "not run" while a row is missing, "reproduces" when every one is decided for it, else "undecided".
    The overall verdict is that of PVP (the paper's loss) by the paper's statistic."""
    rows = []
    for algo in PVPS:
        for stat in ("best_on_test", "val_selected"):
            pvp = _row(table, "authors", algo)
            line: dict[str, Any] = {"method": LABELS[algo], "statistic": stat.replace("_", "-")}
            against, missing, undecided = False, [], False
            for base in BASELINES:
                b = _row(table, "none" if base == "td3" else "authors", base)
                if pvp is None or b is None:
                    missing.append(LABELS[base])
                    line[f"vs {LABELS[base]}"] = "not run"
                    continue
                parts = [("success", _side(pvp, b, stat), "above")]
                if base != "td3":
                    parts.append(("human data", _side(pvp, b, "human_rate"), "below"))
                against |= any(s not in (want, "overlap", "n < 2") for _, s, want in parts)
                undecided |= any(s != want for _, s, want in parts)
                line[f"vs {LABELS[base]}"] = ", ".join(f"{what} {s}" for what, s, _ in parts)
            line["verdict"] = ("not run" if pvp is None else "does not" if against else
                               f"not run ({', '.join(missing)})" if missing else
                               "undecided" if undecided else "reproduces")
            rows.append(line)
    frame = pd.DataFrame(rows)
    return frame, str(frame.verdict.iloc[0])


def _paper(algo: str) -> dict[str, str]:
    p = TABLE_METHODS.get(algo) if algo != "pvp-released" else None
    if p is None:
        return {"paper: success": "–", "paper: human data (rate)": "–", "paper: total safety cost": "–"}
    human = "–" if p["human_data"] is None else f"{p['human_data'] / 1000:.1f}K" + (
        f" ({p['rate']:.2f})" if p.get("rate") is not None else "")
    pm = lambda k: f" ± {p[k + '_pm']:g}" if p.get(k + "_pm") is not None else ""  # noqa: E731
    return {"paper: success": f"{p['success']:g}{pm('success')}", "paper: human data (rate)": human,
            "paper: total safety cost": "–" if p["safety_cost"] is None else f"{p['safety_cost']:g}{pm('safety_cost')}"}


def shown_table(table: pd.DataFrame) -> pd.DataFrame:
    """The Markdown rows: one per (protocol, method), ours beside the paper's."""
    rows = []
    for _, r in table.iterrows():
        ran, human = r.status == "runs", r.algo != "td3"
        row = {"protocol": r.protocol, "method": LABELS.get(r.algo, r.algo), "steps": r.steps,
               "seeds (planned)": f"{r.n} ({r.planned})"}
        for col, head in (("final", "test success: final"), ("val_selected", "val-selected"),
                          ("best_on_test", "best-on-test (optimistic)"), ("human_steps", "human steps"),
                          ("human_rate", "human rate"), ("cost_steps", "cost steps"), ("crash_events", "crash events")):
            text = _ci(r, col, 0 if col in ("human_steps", "cost_steps", "crash_events") else 2)
            row[head] = "not run" if not ran else "–" if col.startswith("human") and not human else text
        rows.append({**row, **_paper(r.algo)})
    return pd.DataFrame(rows)


SCOPES = {"process": "training process", "process tree": "with its child processes", "mixed": "mixed"}


def time_table(table: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Wall and CPU hours per run, and the bound on a snapshot evaluation's wall time the files allow."""
    rows = []
    for _, r in table[table.status == "runs"].iterrows():
        g = runs[(runs.protocol == r.protocol) & (runs.algo == r.algo)]
        rows.append({"protocol": r.protocol, "method": LABELS.get(r.algo, r.algo), "runs": int(r.n),
                     "wall h per run": _ci(r, "wall_h"), "CPU h per run": _ci(r, "cpu_h"),
                     "CPU counted": ", ".join(sorted({SCOPES.get(s, s) for s in g.cpu_scope})),
                     "snapshots per run": " ".join(str(s) for s in sorted(set(g.snapshots))),
                     "eval workers": " ".join(str(w) for w in sorted(set(g.eval_workers))),
                     "snapshot evaluation, s (measured: eval_wall_time / evaluations)": _ci(r, "eval_s", 0),
                     "snapshot evaluation, s (upper bound: wall / snapshots)": _ci(r, "eval_bound_s", 0)})
    return pd.DataFrame(rows)


def plot(table: pd.DataFrame, out: Path, title: str) -> list[Path]:
    """Per protocol: the three test successes per method (mean, 95 % interval) with the paper's success, and
    the human rate with the paper's."""
    protocols = [p for p in ("authors", "idm-guard") if (table.protocol == p).any()] or ["authors"]
    fig = c.new_figure((5.2 * len(protocols), 6.4))
    axes = fig.subplots(2, len(protocols), squeeze=False)
    colours = {"final": "0.6", "val_selected": "tab:blue", "best_on_test": "tab:red"}
    for j, protocol in enumerate(protocols):
        g = table[(table.protocol == protocol) | (table.protocol == "none")]
        algos = [a for a in mr.METHODS if a in set(g.algo)]
        for i, algo in enumerate(algos):
            r = g[g.algo == algo].iloc[0]
            for k, col in enumerate(mr.SUCCESS):
                m, lo, hi = (r[f"{col}_{s}"] for s in ("mean", "low", "high"))
                x = i + (k - 1) * 0.27
                if np.isfinite(m):
                    axes[0][j].bar(x, m, 0.27, color=colours[col], label=col.replace("_", "-") if i == 0 else None)
                    axes[0][j].errorbar(x, m, yerr=[[m - lo], [hi - m]], color="k", capsize=2, lw=0.8)
            m, lo, hi = (r[f"human_rate_{s}"] for s in ("mean", "low", "high"))
            if np.isfinite(m) and algo != "td3":
                axes[1][j].bar(i, m, 0.5, color="tab:orange")
                axes[1][j].errorbar(i, m, yerr=[[m - lo], [hi - m]], color="k", capsize=2, lw=0.8)
            paper = TABLE_METHODS.get(algo) if algo != "pvp-released" else None
            if paper:
                axes[0][j].scatter(i, paper["success"], marker="*", s=60, color="k", zorder=3,
                                   label="paper" if i == 0 or algo == "pvp" else None)
                if paper.get("rate"):
                    axes[1][j].scatter(i, paper["rate"], marker="*", s=60, color="k", zorder=3)
            if r.status != "runs":
                axes[0][j].text(i, 0.02, "not run", rotation=90, ha="center", va="bottom", fontsize=7)
        for row, ylabel in ((0, "test success"), (1, "human data (rate)")):
            ax = axes[row][j]
            ax.set_xticks(range(len(algos)), [LABELS.get(a, a) for a in algos], rotation=30, ha="right", fontsize=8)
            ax.set(ylim=(0, 1.05), ylabel=ylabel, title=f"{protocol} human" if row == 0 else "")
        unique = dict(zip(*reversed(axes[0][j].get_legend_handles_labels()), strict=True))  # label -> handle
        axes[0][j].legend(list(unique.values()), list(unique), fontsize=7, loc="upper right")
    fig.suptitle(f"{title}\nbars: mean over seeds, 95 % intervals; stars: the paper's Table 1 (best checkpoint)",
                 fontsize=9)
    return c.save_figure(fig, out / f"{NAME}.png")


def precision_note(runs: pd.DataFrame) -> str:
    """How many runs updated in each ``learner.precision`` (their config.toml's, "auto" resolved by the CPU)."""
    counts = runs["precision"].value_counts().sort_index()
    return ("learner precision (config.toml; \"auto\" resolves by the CPU: bf16 on an AVX-512-bf16 CPU without "
            "AMX, fp32 otherwise, pvp_hitl.learners.variants.resolve_precision): "
            + (", ".join(f"{p} in {n} runs" for p, n in counts.items()) if len(counts) else "no runs"))


def report(dirs: list[Path], out: Path, title: str, notes: list[str], plan: pd.DataFrame | None = None) -> list[Path]:
    """Write the module's files for the runs in ``dirs``, planned by ``plan`` (default the study's)."""
    runs, run_notes = mr.read_study(dirs)
    table = mr.group_table(runs, mr.planned() if plan is None else plan)
    goal, goal_all = goal_verdicts(table)
    order, order_all = order_verdicts(table)
    times = time_table(table, runs)
    out.mkdir(parents=True, exist_ok=True)
    files = plot(table, out, title)
    files.append(write_text(out / f"{NAME}.csv", table.to_csv(index=False)))
    body = [f"# {title}\n", f"{len(runs)} finished runs read; {int(table.planned.sum())} planned by "
            "`paper_figures/studies/metadrive_table1.py`. Protocols: **authors** = the authors' simulated human "
            f"({', '.join(f'{k} = {v}' for k, v in PROTOCOLS['authors'].items())}); **idm-guard** = this framework's "
            "default MetaDrive human; **none** = TD3, no human; the ablation of the authors' human, one part at a "
            "time: **ppo-oracle** = the PPO teacher, this framework's oracle rule, mean actions; **ppo-density** = "
            "with the density rule; **ppo-sampled** = with sampled actions.\n",
            f"Intervals (95 %): test success: {SUCCESS_INTERVAL}; every other column: {c.INTERVAL} (with one seed "
            "the value itself). Best-on-test is "
            "the paper's statistic (\"the performance of the best checkpoint\", §5) and optimistic: it selects "
            "on the test scenes it reports, and its interval treats the selected checkpoint as fixed.\n",
            f"## Goal: PVP ≥ 0.857 best-on-test with ≤ 0.37 human data and ≥ 0.75 val-selected: **{goal_all}**\n",
            c.markdown_table(goal) + "\n",
            f"## The paper's ordering under the authors' human: **{order_all}**\n",
            c.markdown_table(order) + "\n",
            "- above / below: disjoint intervals; overlap: they overlap; n < 2: a side with one seed (no verdict).\n",
            f"## Table 1 beside the paper (`{TABLE_METHODS_LABEL}`)\n", c.markdown_table(shown_table(table)) + "\n",
            "## Time\n", (c.markdown_table(times) if len(times) else "no finished runs") + "\n", "## Notes\n"]
    body += [f"- {n}" for n in [
        "paper columns: Table 1 of the paper (pvp_neurips2023.tex, `tab:comparing-hl-methods`, MetaDrive with real "
        "humans on the keyboard; its RL rows at 1M steps, TD3 here at 40K), typed once in "
        "paper_figures/paper_numbers.py; the paper has no PVP-released row (the released code's loss)",
        "cost steps: MetaDrive's per-step cost summed over training (Table 1's total safety cost); crash events: "
        "its onsets", "time: wall_time and cpu_time of summary.json; cpu_time counts what `CPU counted` says (its "
        "cpu_scope): the training process only for runs before session 13, with its child processes (the simulator, "
        "evaluation workers; runlog/cpu.py) since; with eval.workers = 0 both include the "
        "in-process snapshot evaluations. A snapshot evaluation's own wall time is in summary.json "
        "(eval_wall_time over evaluations) for runs since session 11 (both splits; a loaded machine inflates it); for "
        "older runs wall / snapshots is only an upper bound (it includes training)", precision_note(runs),
        *notes, *run_notes,
        f"commit {c.commit()}"]]
    files.append(write_text(out / f"{NAME}.md", "\n".join(body) + "\n"))
    return files


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Quick: train the tiny study into ``runs_dir/quick`` and report it. Otherwise report the runs under
    ``runs_dir`` (default the committed study runs); nothing is trained."""
    level = c.tier(quick, full)
    if quick:
        frames = [c.run_grid("metadrive", algos, "quick", runs_dir, base=QUICK_BASE,
                             axes={k: [v] for k, v in PROTOCOLS[protocol].items()})
                  for protocol, algos in QUICK.items()]
        plan = pd.DataFrame([{"protocol": p, "algo": a, "seed": 0, "steps": c.BUDGETS["quick"]["metadrive"][0]}
                             for p, algos in QUICK.items() for a in algos])
        failed = [f"{a} {i} failed: {e}" for f in frames
                  for a, i, e, st in zip(f.algo, f.id, f.error, f.status, strict=True) if st != "done"]
        return report([d for f in frames for d in c.done_dirs(f)], out,
                      "MetaDrive Table 1, quick tier (CI, not results)",
                      ["quick tier: 60 steps, 1 scene per split", *failed], plan)
    root = runs_dir or mr.COMMITTED
    return report(run_dirs(root), out, f"MetaDrive Table 1 at 40K under two human protocols ({level} tier: read "
                  "from run files)", [f"runs: {c.shown_path(root)}"])
