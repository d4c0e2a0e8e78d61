"""Helpers for the analysis tests: synthetic step logs, a numpy simulated human, run directories.

Kept free of torch and of pvp_hitl, like the package under test.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from hypothesis import strategies as st

BASE_CONFIG: dict[str, Any] = {
    "task": "synthetic",
    "algo": "pvp",
    "steps": 0,
    "seed": 0,
    "human": {"kind": "simulated", "epsilon": 0.0, "kappa": 0.0, "delay": 0, "release_after": 1,
              "profile": ""},
    "learner": {"gamma": 0.99},
}


def frame_from_arrays(episode_lengths: list[int], intervene, v_novice, v_human, *,
                      last_complete: bool = True, terminated_last: bool = True) -> pd.DataFrame:
    """A steps.csv-shaped frame from per-step indicator arrays (the invariant fills violation_behavior)."""
    n = int(sum(episode_lengths))
    i = np.asarray(intervene, dtype=np.int64)
    cn = np.asarray(v_novice, dtype=np.int64)
    ch = np.asarray(v_human, dtype=np.int64)
    assert i.shape == cn.shape == ch.shape == (n,)
    episode = np.repeat(np.arange(len(episode_lengths)), episode_lengths)
    t = np.concatenate([np.arange(k) for k in episode_lengths])
    ends = np.cumsum(episode_lengths) - 1
    terminated = np.zeros(n, dtype=np.int64)
    truncated = np.zeros(n, dtype=np.int64)
    for k, end in enumerate(ends):
        if k == len(ends) - 1 and not last_complete:
            break
        (terminated if terminated_last or k % 2 == 0 else truncated)[end] = 1
    c = (1 - i) * cn + i * ch
    takeover_start = np.zeros(n, dtype=np.int64)
    takeover_start[(i == 1) & (np.r_[0, i[:-1]] == 0)] = 1
    takeover_start[(i == 1) & (t == 0)] = 1
    return pd.DataFrame({
        "step": np.arange(n), "episode": episode, "t": t, "intervene": i, "takeover_start": takeover_start,
        "violation_novice": cn, "violation_human": ch, "violation_behavior": c,
        "terminated": terminated, "truncated": truncated, "success": terminated.copy(),
        "reward": terminated.astype(float), "cost": c.astype(float),
        "action_novice": np.zeros(n, dtype=np.int64), "action_human": np.zeros(n, dtype=np.int64),
        "action_behavior": np.zeros(n, dtype=np.int64),
    })


@st.composite
def step_logs(draw, max_episodes: int = 6, max_length: int = 40) -> pd.DataFrame:
    """Arbitrary logs: random episode lengths, endings, and indicators consistent with the invariant."""
    lengths = draw(st.lists(st.integers(1, max_length), min_size=1, max_size=max_episodes))
    n = sum(lengths)
    bits = draw(st.lists(st.tuples(st.booleans(), st.booleans(), st.booleans()), min_size=n, max_size=n))
    arr = np.array(bits, dtype=np.int64).reshape(n, 3)
    return frame_from_arrays(lengths, arr[:, 0], arr[:, 1], arr[:, 2],
                             last_complete=draw(st.booleans()), terminated_last=draw(st.booleans()))


def simulate_human(*, n_episodes: int, horizon: int, p_violate: float, delay: int = 0, kappa: float = 0.0,
                   epsilon: float = 0.0, p_end: float = 0.0, seed: int = 0) -> pd.DataFrame:
    """A delayed, parametric human sharing control with a random novice, in plain numpy.

    Each step the novice violates with probability ``p_violate``. A violation seen while the human is
    neither in control nor already reacting is missed with probability ``kappa``; otherwise a takeover
    starts ``delay`` steps later (``delay=0``: at the violating step itself). In control, the human's
    action is undesired with probability ``epsilon``; the human hands back control after the first
    step at which the novice's proposal is acceptable. Episodes end with probability ``p_end`` per
    step (terminated) or at ``horizon`` (truncated).
    """
    rng = np.random.default_rng(seed)
    cols: dict[str, list] = {k: [] for k in ("episode", "t", "intervene", "violation_novice",
                                             "violation_human", "terminated", "truncated")}
    for ep in range(n_episodes):
        in_control, start_at = False, -1
        for t in range(horizon):
            cn = int(rng.random() < p_violate)
            if not in_control and start_at < 0 and cn and rng.random() >= kappa:
                start_at = t + delay
            if not in_control and start_at >= 0 and t >= start_at:
                in_control, start_at = True, -1
            i = int(in_control)
            ch = int(rng.random() < epsilon)
            if in_control and cn == 0:
                in_control = False
            term = int(rng.random() < p_end)
            trunc = int(not term and t == horizon - 1)
            for k, v in zip(cols, (ep, t, i, cn, ch, term, trunc), strict=True):
                cols[k].append(v)
            if term:
                break
    lengths = np.bincount(np.asarray(cols["episode"]), minlength=n_episodes).tolist()
    df = frame_from_arrays(lengths, cols["intervene"], cols["violation_novice"], cols["violation_human"])
    df["terminated"] = cols["terminated"]
    df["truncated"] = cols["truncated"]
    return df


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(config: dict[str, Any]) -> str:
    lines = [f"{k} = {_toml_value(v)}" for k, v in config.items() if not isinstance(v, dict)]
    for k, table in config.items():
        if isinstance(table, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in table.items()]
    return "\n".join(lines) + "\n"


def merged_config(**overrides: Any) -> dict[str, Any]:
    """BASE_CONFIG with top-level keys and ``human=``/``learner=`` dicts merged in."""
    cfg = json.loads(json.dumps(BASE_CONFIG))
    for k, v in overrides.items():
        if isinstance(v, dict):
            cfg.setdefault(k, {}).update(v)
        else:
            cfg[k] = v
    return cfg


def write_run(path: Path, steps: pd.DataFrame | None, *, config: dict[str, Any] | None = None,
              eval_df: pd.DataFrame | None = None, summary: dict[str, Any] | None = None) -> Path:
    """Write a run directory (any part set to None is left out; ``config=None`` uses BASE_CONFIG)."""
    path.mkdir(parents=True, exist_ok=True)
    cfg = merged_config() if config is None else config
    (path / "config.toml").write_text(to_toml(cfg))
    if steps is not None:
        steps.to_csv(path / "steps.csv", index=False)
    if eval_df is not None:
        eval_df.to_csv(path / "eval.csv", index=False)
    if summary is not None:
        (path / "summary.json").write_text(json.dumps(summary))
    return path


def eval_frame(steps: list[int], success: list[float]) -> pd.DataFrame:
    n = len(steps)
    return pd.DataFrame({
        "step": steps, "success_rate": success, "episodic_return": np.linspace(0, 1, n),
        "episodic_cost": np.linspace(1, 0, n), "route_completion": np.linspace(0.2, 0.9, n),
        "q_behavior": np.nan, "q_novice": np.nan,
    })
