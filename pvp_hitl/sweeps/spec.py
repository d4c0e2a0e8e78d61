"""Sweeps: a grid of runs from a TOML spec, on a local process pool or a Ray cluster, resumable.

Spec (TOML file or the same structure as a dict)::

    batch = 4               # optional, before the tables: up to 4 compatible runs trained together in one
                            # process (the batched engine, docs/design.md); default 1
    [base]                  # a partial RunConfig, the tables of config.toml ("human.epsilon" = ... also works)
    task = "minigrid-empty"
    steps = 300
    [base.learner]
    gradient_steps = 2
    [axes]                  # any config key -> a non-empty list of values; the grid is their product
    "human.epsilon" = [0.0, 0.1]
    algo = ["pvp", "dqn"]
    seed = [0, 1]
    [[exclude]]             # drop every combination matching all the keys of one rule
    algo = "dqn"            # a list value matches any of its elements
    "human.epsilon" = 0.1

Every combination is validated with :meth:`RunConfig.from_dict` before anything runs. ``run.progress``
defaults to false in a sweep (the sweep has its own progress bar over runs).

Run ids: ``{algo}-{task}-{axis values}-s{seed}-{hash8}``, e.g. ``pvp-minigrid-empty-eps0.1-s0-1a2b3c4d``.
``hash8`` is the first 8 hex digits of the sha256 of the canonical JSON (sorted keys, no spaces) of
``RunConfig.to_dict()`` after ints given for float fields are made floats (``0`` and ``0.0`` are one
run). Learner fields left unset stay unset in the hash, so ``batch_size = 256`` given explicitly is a
different id from the DQN default. The run's directory is ``DIR/runs/<id>``, the layout of
``pvp-hitl train``; the same id in a later, larger sweep into the same DIR is reused, not re-run.
A default of ``RunConfig`` that changes between versions changes the ids of the runs that rely on it,
so an old spec then runs them again (a different configuration is a different run). Fields added since
(``learner.precision``, ``learner.adam``, ``learner.device``, the human's ``action_noise``, ``action_sigma``,
``lapse_length``, ``no_brake``, ``takeover_rule``, ``density_threshold``, ``run.monitor_bound``; the fatigue
fields default to None and are left out anyway) stay out of the config and the id while at their defaults.

Index: ``DIR/index.sqlite`` (WAL; only the driver process writes). Table ``runs``: ``id`` (primary key),
``config`` (canonical JSON), ``axes`` (JSON of this run's axis values), ``status``
(pending/running/done/failed), ``attempts``, ``started_at``/``ended_at`` (ISO 8601 UTC), ``duration``
(s, of the last attempt), ``worker`` (host:pid), ``mode`` (trained/resumed/existing), ``error`` (the
traceback of the last failure), ``summary`` (summary.json as JSON). Table ``meta``: the last spec,
its axis keys and run ids (what ``pvp-hitl report`` aggregates).

Resuming: a run is done only when ``summary.json`` exists (train writes it atomically, last). On a new
invocation done runs are skipped; a run whose summary exists is marked done whatever the index says;
a pending/running one is resumed from its checkpoint (``pvp_hitl.run.trainer.resume``), or restarted when it
has none; a failed one is re-run from scratch only with ``retry_failed``. One driver per DIR at a time
(a lock file); a worker holds a per-run lock, so a worker orphaned by a killed driver finishes before
the same run is touched again. With Ray on a cluster, DIR must be on a file system every node sees.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import re
import tomllib
from pathlib import Path
from typing import Any

from human_models.params import PARAMS as HUMAN_PARAMS
from pvp_hitl.config import TABLES, RunConfig, set_key
from pvp_hitl.learners.variants import resolve_precision, variant
from pvp_hitl.sweeps.index import Run
from pvp_hitl.tasks import task_class
from pvp_hitl.validation import check_values, validate_config

SPEC_KEYS = ("base", "axes", "exclude", "batch")
# a readable prefix per axis key in run ids; the human's come from its declaration (HumanParams' fields)
_ABBREV = {"human.kind": "human", "learner.gradient_steps": "gs", "learner.lr": "lr",
           **{f"human.{p.name}": p.abbrev for p in HUMAN_PARAMS}}
_FIXED_IN_ID = ("algo", "task", "seed")
# fields added after sweeps had ids: left out of a run's config (and so of its id) while at their default
_NEW_DEFAULTS = {("learner", "precision"): "auto", ("learner", "adam"): "fused", ("learner", "device"): "cpu",
                 ("eval", "workers"): 0,
                 **{("human", p.name): p.default for p in HUMAN_PARAMS if not p.in_old_ids and p.default is not None}}
_NEW_DEFAULTS[("run", "monitor_bound")] = "off"


class SpecError(ValueError):
    """A sweep spec is invalid (raised before any run starts)."""


# -- spec -----------------------------------------------------------------------------------------


def config_keys() -> dict[str, Any]:
    """Every dotted config key with its default (``learner.batch_size`` -> None, ...)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(RunConfig):
        if f.name in TABLES:
            for sub in dataclasses.fields(TABLES[f.name]):
                out[f"{f.name}.{sub.name}"] = getattr(TABLES[f.name](), sub.name)
        else:
            out[f.name] = getattr(RunConfig(), f.name)
    return out


def _check_key(key: Any, where: str, *, tables: bool = True) -> None:
    known = config_keys()
    if isinstance(key, str) and key.startswith("task_options.") and len(key) > len("task_options."):
        return  # a keyword of the task's constructor: the task checks it when the run starts
    if not isinstance(key, str) or (key not in known and not (tables and key in (*TABLES, "task_options"))):
        raise SpecError(f"{where}: unknown config key {key!r}; known keys: {', '.join(known)}")


def _is_float_field(f: dataclasses.Field) -> bool:
    """A float field, also one defaulting to None (``lr: float | None``)."""
    kinds = {t.strip() for t in str(f.type).split("|")}
    return isinstance(f.default, float) or ("float" in kinds and "int" not in kinds)


def _floats(obj: Any, cls: type = RunConfig) -> Any:
    """``obj`` with ints in float fields made floats (so that 0 and 0.0 are the same run)."""
    for f in dataclasses.fields(cls):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            _floats(value, type(value))
        elif _is_float_field(f) and isinstance(value, int) and not isinstance(value, bool):
            setattr(obj, f.name, float(value))
    return obj


def _build(data: dict[str, Any], where: str, *, whole: bool = False) -> RunConfig:
    """The config of ``data``; each value checked, and with ``whole`` the combination too."""
    check = validate_config if whole else check_values
    try:
        return _floats(check(RunConfig.from_dict(data)))
    except (ValueError, TypeError) as err:
        raise SpecError(f"{where}: {err}") from None


def _merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` (dotted keys or nested tables) merged in, key by key."""
    data = json.loads(json.dumps(base))  # deep copy
    for key, value in overrides.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                set_key(data, f"{key}.{sub}", v)
        else:
            set_key(data, key, value)
    return data


def load_spec(spec: str | Path | dict[str, Any]) -> dict[str, Any]:
    """Read a spec (a TOML path or a dict) and check its shape."""
    if isinstance(spec, str | Path):
        path = Path(spec)
        try:
            spec = tomllib.loads(path.read_text())
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
            raise SpecError(f"cannot read sweep spec {path}: {err}") from None
    if not isinstance(spec, dict):
        raise SpecError(f"a sweep spec is a table with {', '.join(SPEC_KEYS)}, got {type(spec).__name__}")
    unknown = set(spec) - set(SPEC_KEYS)
    if unknown:
        raise SpecError(f"unknown sweep spec key(s): {', '.join(sorted(unknown))}; known: {', '.join(SPEC_KEYS)}")
    base, axes, exclude = spec.get("base", {}), spec.get("axes", {}), spec.get("exclude", [])
    if not isinstance(base, dict) or not isinstance(axes, dict):
        raise SpecError("[base] and [axes] must be tables")
    if isinstance(exclude, dict):
        exclude = [exclude]
    if not isinstance(exclude, list) or not all(isinstance(rule, dict) and rule for rule in exclude):
        raise SpecError("exclude must be a list of non-empty tables ([[exclude]])")
    batch = spec.get("batch", 1)
    if not isinstance(batch, int) or isinstance(batch, bool) or batch < 1:
        raise SpecError(f"batch must be a positive integer (runs trained together in one process), got {batch!r}")
    return {"base": base, "axes": axes, "exclude": exclude, "batch": batch}


def _matches(rule: dict[str, Any], flat: dict[str, Any]) -> bool:
    for key, want in rule.items():
        if key not in flat:  # a task option the combination does not set
            return False
        have = flat[key]
        if isinstance(want, list) and not isinstance(have, list):
            if have not in want:
                return False
        elif have != want:
            return False
    return True


def _flat(cfg: RunConfig) -> dict[str, Any]:
    flat = {key: (getattr(getattr(cfg, key.split(".")[0]), key.split(".")[1]) if "." in key else getattr(cfg, key))
            for key in config_keys()}
    return flat | {f"task_options.{k}": v for k, v in (cfg.task_options or {}).items()}


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return format(value, "g")
    if isinstance(value, list | tuple):
        return "x".join(_fmt(v) for v in value)
    return str(value)


def run_id(config: dict[str, Any], axes: dict[str, Any]) -> str:
    """``{algo}-{task}-{axis values}-s{seed}-{hash8}`` (see the module docstring)."""
    canonical = json.dumps(config, sort_keys=True, separators=(",", ":"))
    digest = hashlib.sha256(canonical.encode()).hexdigest()[:8]
    parts = [str(config["algo"]), str(config["task"])]
    parts += [_ABBREV.get(k, k.rsplit(".", 1)[-1]) + _fmt(v) for k, v in axes.items() if k not in _FIXED_IN_ID]
    readable = re.sub(r"[^A-Za-z0-9.+_-]", "_", "-".join(parts))[:100]
    return f"{readable}-s{config['seed']}-{digest}"


def expand(spec: str | Path | dict[str, Any]) -> list[Run]:
    """Every run of the spec, validated, in grid order (the last axis varies fastest); an error in a spec
    file names the file."""
    data = load_spec(spec)
    try:
        return _expand(data)
    except ValueError as err:
        if isinstance(spec, str | Path):
            raise SpecError(f"sweep spec {spec}: {err}") from None
        raise


def _expand(spec: dict[str, Any]) -> list[Run]:
    base = _merge({"run": {"progress": False}}, spec["base"])
    _build(base, "[base]")
    axes = spec["axes"]
    for key, values in axes.items():
        _check_key(key, "[axes]")
        if not isinstance(values, list):
            raise SpecError(f"[axes] {key}: give a list of values, got {values!r}")
        if not values:
            raise SpecError(f"[axes] {key} is empty: give at least one value")
        for value in values:
            _build(_merge(base, {key: value}), f"[axes] {key} = {value!r}")
    for rule in spec["exclude"]:
        for key in rule:
            _check_key(key, "[[exclude]]", tables=False)
    runs: dict[str, Run] = {}
    for combo in itertools.product(*axes.values()):
        values = dict(zip(axes, combo, strict=True))
        cfg = _build(_merge(base, values), f"combination {values}", whole=True)
        if any(_matches(rule, _flat(cfg)) for rule in spec["exclude"]):
            continue
        config = cfg.to_dict()
        for (table, key), default in _NEW_DEFAULTS.items():
            if config[table].get(key) == default:
                del config[table][key]
        run = Run(run_id(config, values), config, values)
        if run.id in runs:
            if runs[run.id].config != config:
                raise SpecError(f"two configurations share the id {run.id}; change the sweep")
            raise SpecError(f"the combinations {runs[run.id].axes} and {values} give the same run; "
                            "remove the duplicate axis value")
        runs[run.id] = run
    if not runs:
        raise SpecError("the sweep has no runs: every combination is excluded")
    return list(runs.values())


def precisions(runs: list[Run], flags: frozenset[str] | None = None) -> dict[str, list[str]]:
    """The learners' precision as each run would resolve it on the CPU with ``flags`` (default: this one's):
    precision -> the algos that train at it (:func:`~pvp_hitl.learners.variants.resolve_precision`; SB3 and
    the expert train no learner of ours and are left out)."""
    out: dict[str, set[str]] = {}
    for run in runs:
        learner = run.config.get("learner", {})
        v = variant(run.config["algo"], task_class(run.config["task"]).discrete)
        if v.base in ("sb3", "expert"):
            continue
        resolved = resolve_precision(learner.get("precision", "auto"), v.base, learner.get("device", "cpu"), flags)
        out.setdefault(resolved, set()).add(run.config["algo"])
    return {p: sorted(algos) for p, algos in sorted(out.items())}


def mixed_precision_warning(runs: list[Run], flags: frozenset[str] | None = None) -> str | None:
    """A warning when the sweep's learners would train at different precisions on this CPU, which confounds
    a comparison between them (docs/design.md, "Precision and device"); None when they train at one."""
    found = precisions(runs, flags)
    if len(found) < 2:
        return None
    parts = "; ".join(f"{p}: {', '.join(algos)}" for p, algos in found.items())
    return (f"this sweep's learners train at different precisions on this CPU ({parts}): learner.precision "
            f'"auto" picks per learner and CPU, and a change of precision moves a run as a change of seed does; '
            f'to compare them, set learner.precision = "fp32" (or "bf16") in the spec\'s [base.learner]')


__all__ = ["SpecError", "config_keys", "expand", "load_spec", "mixed_precision_warning", "precisions", "run_id"]
