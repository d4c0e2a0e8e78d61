"""Fig. ``figure:trajectory-main``: top-down views of shared-control episodes of PVP and HACO on highway at
several training stages, the human's takeover segments coloured (the paper marks the human's actions in
yellow), with arrows whose angle is the applied steering and whose length grows with the acceleration.

The ego's path comes from the logged observations (``run.log_observations``): the lane observation of
``highway`` holds the ego's position across the road (-1 to +1 over its 4 m lanes, from 2 m outside the
first lane's centre) and its speed (/ 20 m/s - 1); a Kinematics ego row (``observation_kind =
"kinematics"``, highway-easy) holds y normalised by ±4 m per lane and vx by ±80 m/s. The longitudinal
position is the running sum of the speed · 0.1 s. The paper's claim: PVP's actions are smoother than
HACO's; measured as the mean |Δ steering| of the novice's proposals between consecutive steps.
Writes ``trajectories.{csv,md,png,pdf}``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.runs import load_run
from paper_figures import _common as c
from pvp_hitl.tasks.highway import STEERING_RANGE
from pvp_hitl.tasks.highway.observation import LANE_OBS_SIZE
from runlog.obslog import read_observations

LABEL = "figure:trajectory-main"
TITLE = "Shared-control episodes of PVP and HACO on highway, early, middle and late in training"
TASK = "highway"
ALGOS = ("haco", "pvp")
STAGES = ("early", "middle", "late")
LANE_WIDTH, MAX_SPEED, DT = 4.0, 40.0, 0.1


def ego_path(obs: np.ndarray, lanes: int) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) in metres of the ego over one episode's observations: lane observations (22 floats) or
    Kinematics rows (7 floats per vehicle)."""
    obs = obs.reshape(len(obs), -1)
    if obs.shape[1] == LANE_OBS_SIZE:
        y = (obs[:, 3] + 1.0) / 2.0 * LANE_WIDTH * lanes - LANE_WIDTH / 2
        vx = (obs[:, 2] + 1.0) * 20.0
    else:
        ego = obs.reshape(len(obs), -1, 7)[:, 0]
        y = ego[:, 2] * LANE_WIDTH * lanes
        vx = ego[:, 3] * 2 * MAX_SPEED
    x = np.concatenate([[0.0], np.cumsum(vx[:-1] * DT)])
    return x, y


def stage_picks(complete: list[int], every: list[int]) -> dict[str, int]:
    """The episode shown at each stage: the first, middle and last of the ``complete`` episodes, never one
    episode twice. With fewer than three complete episodes the unfinished ones of ``every`` (in order) are
    drawn from too; with fewer than three episodes in all, the stages shown are fewer (``early`` and
    ``late``, or ``early`` alone)."""
    pool = complete if len(complete) >= len(STAGES) else every
    if len(pool) >= len(STAGES):
        return dict(zip(STAGES, (pool[0], pool[len(pool) // 2], pool[-1]), strict=True))
    return dict(zip(("early", "late")[:len(pool)], pool, strict=False))


def episodes(run_dir: Path) -> dict[str, pd.DataFrame]:
    """Distinct training episodes at the early, middle and late stages (:func:`stage_picks`), each with the
    ego's path."""
    run = load_run(run_dir)
    steps = run.steps.reset_index(drop=True)
    obs = read_observations(run_dir)
    ordinal = steps["episode"].rank(method="dense").astype(int).to_numpy() - 1
    steps["obs_row"] = np.arange(len(steps)) + ordinal  # each earlier episode adds its final observation
    ends = steps.groupby("episode")[["terminated", "truncated"]].max().sum(axis=1) > 0
    picks = stage_picks([e for e in ends.index if ends[e]], list(ends.index))
    lanes = int(run.config.get("task_options", {}).get("lanes_count", 3))
    out = {}
    for stage, ep in picks.items():
        e = steps[steps.episode == ep].copy()
        x, y = ego_path(np.asarray(obs[e.obs_row.to_numpy()]), lanes)
        e["x"], e["y"] = x, y
        out[stage] = e
    return out


def smoothness(e: pd.DataFrame) -> float:
    """Mean |Δ steering| of the novice's proposals between consecutive steps of one episode."""
    return float(np.abs(np.diff(e["action_novice_0"].to_numpy())).mean()) if len(e) > 1 else float("nan")


def _plot(found: dict[str, dict[str, pd.DataFrame]], out: Path) -> list[Path]:
    fig = c.new_figure((12.0, 1.6 * len(STAGES) * len(ALGOS)))
    axes = fig.subplots(len(STAGES) * len(ALGOS), 1, squeeze=False)[:, 0]
    k = 0
    for algo in ALGOS:
        for stage in STAGES:
            ax, e = axes[k], found.get(algo, {}).get(stage)
            k += 1
            if e is None:
                ax.set_axis_off()
                continue
            human = e["intervene"].to_numpy() == 1
            ax.scatter(e.x[~human], e.y[~human], s=4, color="tab:blue", label="novice")
            ax.scatter(e.x[human], e.y[human], s=6, color="gold", label="human takeover")
            every = slice(None, None, 5)
            angle = e["action_behavior_0"].to_numpy()[every] * STEERING_RANGE
            length = 1.0 + e["action_behavior_1"].to_numpy()[every]
            ax.quiver(e.x.to_numpy()[every], e.y.to_numpy()[every], length * np.cos(angle), length * np.sin(angle),
                      angles="xy", scale_units="xy", scale=0.25, width=0.002, color="k", alpha=0.6)
            done = "" if bool(e.terminated.max() or e.truncated.max()) else " (unfinished)"
            ax.set(ylabel="y (m)", title=f"{algo}, {stage} in training: episode {int(e.episode.iloc[0])}{done}, "
                   f"{len(e)} steps, takeover rate {human.mean():.2f}, success {int(e.success.max())}", ylim=(-3, 11))
            ax.invert_yaxis()
            ax.title.set_fontsize(8)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("x along the road (m)")
    c.title(fig, TITLE, "blue: the novice in control; gold: the human's takeovers; arrows: the applied steering "
            "(angle) and acceleration (length), every 5th step")
    return c.save_figure(fig, out / "trajectories.png")


def make(out: Path, quick: bool = False, full: bool = False, runs_dir: Path | None = None) -> list[Path]:
    """Train PVP and HACO on highway with observations logged; plot and tabulate episodes at three stages."""
    level = c.tier(quick, full)
    frame = c.run_grid(TASK, ALGOS, level, runs_dir, base={"run": {"log_observations": True}}, seeds=(0,))
    found = {Path(d).name.split("-")[0]: episodes(Path(d)) for d in c.done_dirs(frame)}
    rows = []
    for algo, stages in found.items():
        for stage, e in stages.items():
            rows.append({"algo": algo, "stage": stage, "episode": int(e.episode.iloc[0]), "steps": len(e),
                         "takeover rate": round(float(e.intervene.mean()), 3), "success": int(e.success.max()),
                         "novice |Δ steering|": round(smoothness(e), 4), "distance (m)": round(float(e.x.iloc[-1]), 1)})
    table = pd.DataFrame(rows)
    notes = [f"budget: {c.budget_text(TASK, level).split(' x ')[0]} x 1 seed (seed 0), training episodes",
             f"commit {c.commit()}"]
    if not table.empty and set(ALGOS) <= set(table.algo):
        s = table.groupby("algo")["novice |Δ steering|"].mean()
        notes.insert(0, f"mean novice |Δ steering| over the three stages: PVP {s['pvp']:.4f}, HACO {s['haco']:.4f}; "
                        "claim (PVP smoother) " + ("reproduces" if s["pvp"] < s["haco"] else "does not reproduce")
                        + " (one seed: no interval)")
    notes.append(f"the paper's figure {LABEL}")
    return c.write_outputs(out, "trajectories", table, f"{TITLE} ({level} budget)", notes) + _plot(found, out)
