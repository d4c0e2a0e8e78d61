"""Hyper-parameters chosen per human on validation (issue #31): does a verdict of the study survive giving each
method the value of its key hyper-parameter that suits the human?

The study fixes each learner's hyper-parameters once: PVP's gradient steps per environment step at appendix F's
32, the imitation baselines' passes over their data at 500 (chosen with the perfect human). Under a noisy human
either may be the wrong value (``results/checks/minigrid-imitation-passes-noise/``). Here each method x human
setting takes the value of its key hyper-parameter (:data:`TUNED`) with the highest mean *validation* success over
the study's seeds (the validation score of the evaluation selected on validation: ``summary.json``'s
``best_eval.val``), among the values with a run at each of those seeds; a tie keeps the study's value. The number
reported is the chosen value's *test* success (the test scenes are not the validation scenes, so the choice never
sees what it is scored on); then PVP (its chosen value) against the best baseline (theirs), by the rule of
:mod:`paper_figures.human_verdicts`, beside the same verdict at the study's values. Only the human settings where
every method has runs at more than one value are judged ("tuned"); the others keep the study's verdict.
The choice uses the study's training seeds; the stricter verdict "chosen on the other seeds" scores each seed at
the value its other seeds chose (leave one seed out), so that no score chose its own value.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from analysis.selection import choose_on_validation, held_out_scores, scores_at
from paper_figures import _common as c
from paper_figures.human_settings import KEYS, read_runs, run_dirs, setting_order
from paper_figures.human_verdicts import DEMONSTRATIONS_ONLY, LABELS, PVP, best_baseline, verdict
from runlog.atomic import write_text

#: each method's tuned hyper-parameter: a [learner] key of its config.toml
TUNED = {"pvp": "gradient_steps", "hg-dagger": "round_epochs", "iwr": "round_epochs", "bc": "bc_epochs"}
DEFAULT = "default"  # the value of a key a config.toml leaves out (the learner's own default)
VERDICT_COLUMNS = [f"{col} ({values})" for which in ("best", "best interactive")
                   for values in ("study's values", "chosen on validation", "chosen on the other seeds")
                   for col in (f"{which} baseline", f"PVP vs {which}")]


def _text(value: Any) -> str:
    return value if isinstance(value, str) else f"{value:g}"


def annotate(runs: pd.DataFrame, in_study: bool) -> pd.DataFrame:
    """``runs`` (:func:`~paper_figures.human_settings.read_runs`' rows) of the methods of :data:`TUNED`, with
    ``value`` (its tuned key in ``config.toml``, :data:`DEFAULT` where it is left out), ``val`` (the validation
    success of its evaluation selected on validation; NaN without one) and ``in_study``."""
    rows = runs[runs.algo.isin(list(TUNED))].copy()
    values, vals = [], []
    for algo, d in zip(rows.algo, rows.dir, strict=True):
        learner = tomllib.loads((Path(d) / "config.toml").read_text()).get("learner", {})
        values.append(learner.get(TUNED[algo], DEFAULT))
        best = json.loads((Path(d) / "summary.json").read_text()).get("best_eval") or {}
        vals.append(float((best.get("val") or {}).get("success_rate", math.nan)))
    return rows.assign(value=values, val=vals, in_study=in_study)


def choose(runs: pd.DataFrame) -> pd.DataFrame:
    """Per study cell (task, budget, method, human setting with a run of :func:`annotate` ``in_study``): each
    value's mean validation success over the study's seeds (``values``, text), the ``chosen`` value
    (:func:`analysis.selection.choose_on_validation`, the study's value preferred) and the ``study_value``, and
    the per-seed test successes of both (``chosen_scores``, ``study_scores``: lists, seed order) with their mean
    [interval] as text; and, leaving one seed out (:func:`analysis.selection.held_out_scores`), each seed's value
    chosen on the other seeds (``held-out choices``) and its test success there (``held_out_scores``)."""
    runs = runs.drop_duplicates([*KEYS, "value", "seed"])  # the same run committed twice (a check that repeats one)
    runs = runs[runs.groupby(KEYS, sort=False).in_study.transform("any").astype(bool)]  # the study's cells only

    def study_value(g: pd.DataFrame) -> Any:  # that of the cell's first study run
        return g.value[g.in_study].iloc[0]

    choices = choose_on_validation(runs, KEYS, "value", val="val", preferred=study_value)
    rows = []
    for _, ch in choices.iterrows():
        scores = {v: scores_at(runs, ch, KEYS, "value", v, "success") for v in (ch.chosen, ch.preferred)}
        held = held_out_scores(runs, ch, KEYS, "value", "success", val="val", preferred=study_value)
        held_scores = [score for _, score in held]
        order = runs.order[(runs.human == ch.human) & runs.in_study].iloc[0]
        rows.append({**{k: ch[k] for k in KEYS}, "order": order, "key": TUNED[ch.algo], "seeds": len(ch.seeds),
                     "values": ", ".join(f"{_text(v)}: {m:.2f}" for v, m in ch.validation.items()),
                     "study_value": ch.preferred, "chosen": ch.chosen, "tuned": len(ch.validation) > 1,
                     "study success": c.fmt_ci(*c.bootstrap_ci(scores[ch.preferred])),
                     "chosen success": c.fmt_ci(*c.bootstrap_ci(scores[ch.chosen])),
                     "held-out choices": ", ".join("–" if v is None else _text(v) for v, _ in held),
                     "held-out success": c.fmt_ci(*c.bootstrap_ci(held_scores)),  # NaN dropped
                     "study_scores": scores[ch.preferred], "chosen_scores": scores[ch.chosen],
                     "held_out_scores": held_scores})
    return pd.DataFrame(rows, columns=[*KEYS, "order", "key", "seeds", "values", "study_value", "chosen", "tuned",
                                       "study success", "chosen success", "held-out choices", "held-out success",
                                       "study_scores", "chosen_scores", "held_out_scores"])


def _judge(cell: pd.DataFrame, scores: str, labels: Mapping[str, str], leave_out: tuple[str, ...] = ()
           ) -> tuple[str, str]:
    pvp = cell[cell.algo == PVP]
    bases = {a: s for a, s in zip(cell.algo, cell[scores], strict=True) if a != PVP and a not in leave_out}
    best = best_baseline(bases)
    if pvp.empty or best is None:
        return "–", "n/a"
    return labels.get(best, best), verdict(pvp[scores].iloc[0], bases[best])


def tuned_verdicts(chosen: pd.DataFrame, labels: Mapping[str, str] = LABELS) -> pd.DataFrame:
    """Per task, budget and human setting where every method was tuned: PVP against the best baseline, and the
    best interactive one (not :data:`~paper_figures.human_verdicts.DEMONSTRATIONS_ONLY`), at the study's values
    and at the values chosen on validation."""
    rows = []
    for (task, steps), t in chosen.groupby(["task", "steps"], sort=False):
        for human in setting_order(t):
            cell = t[t.human == human]
            if not cell.tuned.all() or PVP not in set(cell.algo):
                continue
            row = {"task": task, "steps": steps, "human": human,
                   "chosen": ", ".join(f"{labels.get(a, a)} {k} {_text(v)}" for a, k, v in
                                       zip(cell.algo, cell.key, cell.chosen, strict=True))}
            for which, leave_out in (("best", ()), ("best interactive", DEMONSTRATIONS_ONLY)):
                for values, scores in (("study's values", "study_scores"), ("chosen on validation", "chosen_scores"),
                                       ("chosen on the other seeds", "held_out_scores")):
                    base, result = _judge(cell, scores, labels, leave_out)
                    row[f"{which} baseline ({values})"], row[f"PVP vs {which} ({values})"] = base, result
            rows.append(row)
    return pd.DataFrame(rows, columns=["task", "steps", "human", "chosen", *VERDICT_COLUMNS])


def report(study_runs: pd.DataFrame, tuning_dirs: Iterable[Path], out: Path,
           labels: Mapping[str, str] = LABELS) -> tuple[list[Path], str]:
    """``human_sweep_tuned.csv`` (per method x human: the values tried, their validation means, the choice and both
    test successes) and ``human_sweep_tuned_verdicts.csv`` into ``out``; returns them and the section's markdown."""
    tuning_dirs = list(tuning_dirs)
    extra, _ = read_runs([run for d in tuning_dirs for run in run_dirs(d)])
    runs = pd.concat([annotate(study_runs, True), annotate(extra, False)], ignore_index=True)
    chosen = choose(runs)
    judged = tuned_verdicts(chosen, labels)
    shown = chosen[chosen.tuned.astype(bool)].drop(columns=["tuned", "study_scores", "chosen_scores",
                                                            "held_out_scores", "order"])
    files = [write_text(out / "human_sweep_tuned.csv", shown.to_csv(index=False)),
             write_text(out / "human_sweep_tuned_verdicts.csv", judged.to_csv(index=False))]
    if shown.empty:
        return files, "No method has runs at more than one value of its tuned hyper-parameter.\n"
    text = ("Each method's key hyper-parameter (PVP: gradient steps per environment step; HG-DAgger, IWR: passes "
            "over their data, `round_epochs`; BC: `bc_epochs`) chosen per human setting on the validation scenes "
            "(the highest mean validation success over the study's seeds; a tie keeps the study's value), scored "
            "on the test scenes. `values`: each value's mean validation success. `held-out choices`: per seed, the "
            "value chosen on the other seeds alone (leave one seed out), and `held-out success` each seed's test "
            "success at its held-out value, so that no seed's score took part in choosing its value. Runs: the "
            "study's and "
            f"{', '.join(c.shown_path(str(d)) for d in tuning_dirs)}.\n\n"
            f"{c.markdown_table(shown)}\n\nPVP against the best baseline, at the study's values and at the chosen "
            f"ones (the settings where every method was tuned):\n\n{c.markdown_table(judged)}\n")
    return files, text


__all__ = ["TUNED", "annotate", "choose", "report", "tuned_verdicts"]
