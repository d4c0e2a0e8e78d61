"""The human settings of the imperfect-human study (issue #31) and the study's runs, read from their files.

A *human setting* is what a run's ``[human]`` table changes about the perfect human (the defaults of
:class:`~human_models.params.HumanParams`: ε = κ = 0, no delay, the expert's exact action), named in words:
"ε 0.3", "κ 0.5", "delay 3", "σ 0.3", "lapses L 20 at κ 0.3", "keyboard", "no brake", "fatigue κ 0→0.5",
or "perfect" when nothing differs; an algorithm that shares control with no human (TD3, DQN, ...) is
"no human" whatever its table says, and a person at the controls is "person (keyboard)".

:func:`read_runs` reads every finished run under a directory from its ``config.toml`` and ``summary.json``
(the method, task, seed and human come from the config, never from a directory name);
:func:`study_design` expands the study's sweep specs into the runs they ask for, with the size of the
co-trained group (``--batch``) each run was trained in, which :func:`cpu_hours` needs for runs older than
``summary.json``'s ``cpu_time``: a batched run's ``summary.json`` records the group's shared wall time.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from human_models.params import HumanParams

PERFECT = "perfect"
NO_HUMAN = "no human"
#: the order of the settings on a figure's axis: perfect first, then by the first field that differs
CATEGORIES = ("perfect", "epsilon", "kappa", "delay", "action_noise", "lapse_length", "profile", "no_brake",
              "fatigue", "release_after", "takeover_rule", "other", "person", "no human")
KEYS = ["task", "steps", "algo", "human"]  # a cell of the study: task x budget x method x human setting
_DEFAULTS: dict[str, Any] = {f.name: f.default for f in dataclasses.fields(HumanParams)}
_FATIGUE = {"epsilon": ("ε", "epsilon_end"), "kappa": ("κ", "kappa_end"), "delay": ("delay", "delay_end")}


class Setting(NamedTuple):
    """A human setting: its name in words and the key that orders it on a figure's axis."""

    name: str
    order: tuple[tuple[int, float, str], ...]


def _g(value: Any) -> str:
    return f"{value:g}" if isinstance(value, int | float) and not isinstance(value, bool) else str(value)


def _uses_human(algo: str) -> bool:
    from pvp_hitl.learners.variants import ALGOS  # no torch: the table of variants only

    return ALGOS[algo].human if algo in ALGOS else True


def human_setting(human: Mapping[str, Any], uses_human: bool = True) -> Setting:
    """The setting of a ``[human]`` table: the fields that differ from the perfect human, in words.

    Missing fields (a config written before a field existed) take the perfect human's value; fields
    :class:`~human_models.params.HumanParams` does not know are ignored (they cannot be compared)."""
    if not uses_human:
        return Setting(NO_HUMAN, ((CATEGORIES.index(NO_HUMAN), 0.0, ""),))
    kind = human.get("kind", "simulated")
    if kind != "simulated":
        return Setting(f"person ({kind})", ((CATEGORIES.index("person"), 0.0, str(kind)),))
    p = {**_DEFAULTS, **{k: v for k, v in human.items() if k in _DEFAULTS}}
    parts: list[tuple[int, float, str]] = []

    def add(category: str, text: str, value: Any = 0.0) -> None:
        parts.append((CATEGORIES.index(category), float(value) if isinstance(value, int | float) else 0.0, text))

    lapses = p["lapse_length"] > 1
    for name in ("epsilon", "kappa", "delay"):
        fatigued, in_lapse = p[_FATIGUE[name][1]] is not None, name == "kappa" and lapses
        if p[name] and not fatigued and not in_lapse:
            add(name, f"{_FATIGUE[name][0]} {_g(p[name])}", p[name])
    if p["action_noise"] != "none":
        add("action_noise", ("" if p["action_noise"] == "gaussian" else f"{p['action_noise']} noise ")
            + f"σ {_g(p['action_sigma'])}", p["action_sigma"])
    if lapses:
        at = f" at κ {_g(p['kappa'])}" if p["kappa_end"] is None else ""
        add("lapse_length", f"lapses L {_g(p['lapse_length'])}{at}", p["lapse_length"])
    if p["profile"]:
        add("profile", str(p["profile"]))
    if p["no_brake"]:
        add("no_brake", "no brake")
    moving = [(sym, p[name], p[end]) for name, (sym, end) in _FATIGUE.items() if p[end] is not None]
    if moving:
        add("fatigue", "fatigue " + ", ".join(f"{sym} {_g(a)}→{_g(b)}" for sym, a, b in moving), moving[0][2])
    if p["release_after"] != _DEFAULTS["release_after"]:
        add("release_after", f"release after {_g(p['release_after'])}", p["release_after"])
    if p["takeover_rule"] != _DEFAULTS["takeover_rule"]:
        extra = "" if p["density_threshold"] == _DEFAULTS["density_threshold"] else f" at {_g(p['density_threshold'])}"
        sigma = f" σ {_g(p['action_sigma'])}" if p["action_sigma"] and p["action_noise"] == "none" else ""
        add("takeover_rule", f"{p['takeover_rule']} rule{extra}{sigma}")
    named = {"epsilon", "kappa", "delay", "action_noise", "action_sigma", "lapse_length", "profile", "no_brake",
             "kappa_end", "epsilon_end", "delay_end", "release_after", "takeover_rule", "density_threshold"}
    for name in _DEFAULTS:  # a field added later: named by its key until it gets words here
        if name not in named and p[name] != _DEFAULTS[name]:
            add("other", f"{name} {_g(p[name])}")
    if not parts:
        return Setting(PERFECT, ((0, 0.0, ""),))
    parts.sort()
    return Setting(", ".join(text for _, _, text in parts), tuple(parts))


def _config_row(cfg: Mapping[str, Any]) -> dict[str, Any]:
    algo = str(cfg.get("algo", ""))
    uses = _uses_human(algo)
    setting = human_setting(cfg.get("human") or {}, uses)
    return {"task": str(cfg.get("task", "")), "steps": int(cfg.get("steps", 0)), "algo": algo,
            "human": setting.name, "order": setting.order, "seed": int(cfg.get("seed", 0)), "uses_human": uses}


def run_dirs(root: Path) -> list[Path]:
    """The run directories under ``root``, at any depth: each ``summary.json`` beside a ``config.toml``."""
    return [p.parent for p in sorted(Path(root).rglob("summary.json")) if (p.parent / "config.toml").exists()]


def planned_dirs(dirs: Iterable[Path], specs: Iterable[Mapping[str, Any]]) -> tuple[list[Path], list[str]]:
    """The run directories of ``dirs`` named by a run id of ``specs``, and a note on those left out: a committed
    run the plan no longer asks for (superseded, e.g. highway's bf16 PVP runs, session 14) is kept in the
    repository but not pooled with the plan's runs."""
    from pvp_hitl.sweeps.spec import expand

    ids = {r.id for spec in specs for r in expand(spec)}
    dirs = list(dirs)
    kept = [d for d in dirs if d.name in ids]
    left = sorted(d.name for d in dirs if d.name not in ids)
    note = f"{len(left)} committed runs outside the plan left out (superseded): {', '.join(left)}"
    return kept, [note] if left else []


def finished_runs(dirs: Iterable[Path], notes: list[str], *, name: Callable[[Path], str] = str,
                  parse: Callable[[dict[str, Any]], Any] = lambda cfg: None,
                  stopped: bool = False) -> Iterator[tuple[Path, dict[str, Any], dict[str, Any], Any]]:
    """Each finished run of ``dirs``: (directory, its ``config.toml``, its ``summary.json``, ``parse(config)``).

    Left out, with a line in ``notes`` naming the run by ``name(directory)``: a run whose files (or ``parse``)
    fail, one with fewer steps than it was configured for (with ``stopped``, also one a stop ended), and the same
    run twice (an equal summary digest)."""
    seen: dict[Any, str] = {}
    for d in map(Path, dirs):
        try:
            cfg, s = tomllib.loads((d / "config.toml").read_text()), json.loads((d / "summary.json").read_text())
            steps, parsed = int(cfg.get("steps", 0)), parse(cfg)
        except (OSError, ValueError, TypeError) as err:  # TOMLDecodeError and JSONDecodeError are ValueErrors
            notes.append(f"{name(d)}: left out, unreadable ({str(err).splitlines()[0]})")
            continue
        if int(s.get("total_steps", 0)) < steps or (stopped and s.get("stopped_by")):
            by = f", stopped by {s['stopped_by']}" if stopped and s.get("stopped_by") else ""
            notes.append(f"{name(d)}: left out, unfinished ({s.get('total_steps', 0)} of {steps} steps{by})")
            continue
        digest = s.get("sha256")
        if digest and digest in seen:
            notes.append(f"{name(d)}: left out, the same run as {seen[digest]} (equal summary digest)")
            continue
        seen[digest] = name(d)
        yield d, cfg, s, parsed


def read_runs(dirs: Iterable[Path]) -> tuple[pd.DataFrame, list[str]]:
    """One row per finished run of ``dirs`` (see :func:`run_dirs`), and notes on what was left out
    (unreadable, unfinished, the same run twice).

    Columns: :data:`KEYS`, ``order``, ``seed``, ``uses_human``, ``success`` (the test success of the
    evaluation selected on validation), ``final`` (the last evaluation's test success), ``human_data``
    (fraction of training steps in human control; NaN without a human), ``wall_time`` (s), ``cpu_time`` (s, the
    training process's CPU time over every segment; NaN for runs older than it) and ``group_size`` (the runs
    that shared that process; NaN likewise), ``dir``."""
    rows, notes = [], []
    for d, _, s, row in finished_runs(dirs, notes, parse=_config_row):
        best, final = s.get("best_eval") or {}, s.get("final_eval") or {}
        rows.append({**row, "success": float(best.get("success_rate", math.nan)),
                     "final": float(final.get("success_rate", math.nan)),
                     "human_data": float(s.get("intervention_rate", math.nan)) if row["uses_human"] else math.nan,
                     "wall_time": float(s.get("wall_time", math.nan)),
                     "cpu_time": float(s.get("cpu_time", math.nan)), "group_size": float(s.get("group_size", math.nan)),
                     "dir": str(d)})
    frame = pd.DataFrame(rows, columns=[*KEYS, "order", "seed", "uses_human", "success", "final", "human_data",
                                        "wall_time", "cpu_time", "group_size", "dir"])
    twice = frame.duplicated([*KEYS, "seed"], keep=False)
    if twice.any():
        notes.append(f"{int(twice.sum())} runs share a task, budget, method, human and seed with another run "
                     "(different configurations otherwise): each counts as a seed")
    return frame, notes


def study_design(specs: Iterable[Path | dict[str, Any]]) -> tuple[pd.DataFrame, list[str]]:
    """The runs the study's sweep specs ask for: one row per run (:data:`KEYS`, ``order``, ``seed``,
    ``group``: the size of the co-trained group the sweep engine forms for it with the spec's ``batch``,
    as a fresh sweep would), and notes on specs that cannot be expanded with today's code."""
    from pvp_hitl.sweeps.driver import group_runs
    from pvp_hitl.sweeps.spec import expand, load_spec

    rows, notes = [], []
    for spec in specs:
        try:
            batch, runs = load_spec(spec)["batch"], expand(spec)
        except (OSError, ValueError) as err:  # SpecError is a ValueError
            notes.append(f"spec {spec if isinstance(spec, Path) else '(dict)'}: not expanded ({err})")
            continue
        for group in group_runs([(r, False) for r in runs], batch):
            rows += [{**_config_row(r.config), "group": len(group)} for r, _ in group]
    frame = pd.DataFrame(rows, columns=[*KEYS, "order", "seed", "uses_human", "group"])
    return frame.drop_duplicates([*KEYS, "seed"]), notes


def cpu_hours(runs: pd.DataFrame, design: pd.DataFrame) -> pd.Series:
    """Per run, its CPU-hours: ``cpu_time`` / 3600 divided by ``group_size`` where its ``summary.json`` has them
    (measured: a run's pauses and a loaded machine do not count; a subprocess's CPU, such as MetaDrive's
    simulator's or an evaluation pool's, only where ``cpu_scope`` is "process tree"), else ``wall_time`` / 3600
    divided by the size of its co-trained group (a group of K runs shares one single-threaded process, whose wall
    time every one of them records); a run the design does not list counts as trained alone."""
    group = runs.merge(design[[*KEYS, "seed", "group"]], on=[*KEYS, "seed"], how="left")["group"]
    by_wall = runs["wall_time"].to_numpy() / 3600 / group.fillna(1).to_numpy()
    by_cpu = runs["cpu_time"].to_numpy() / 3600 / runs["group_size"].fillna(1).to_numpy()
    return pd.Series(np.where(np.isfinite(by_cpu), by_cpu, by_wall), index=runs.index)


def setting_order(*frames: pd.DataFrame) -> list[str]:
    """The human settings of ``frames`` (their ``human`` and ``order`` columns), in axis order."""
    orders: dict[str, Any] = {}
    for frame in frames:
        orders.update(zip(frame["human"], frame["order"], strict=True))
    return sorted(orders, key=lambda name: (orders[name], name))


