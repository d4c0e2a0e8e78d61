"""``pvp-hitl eval RUN``: a saved policy's metrics on a seed split, optionally with a human in the loop
and an MP4 of the episodes (:mod:`pvp_hitl.run.video`: cropped to the scene, an episode/step overlay, the
takeover steps framed red)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from human_models import StopRequested
from pvp_hitl.envs.humans import resolve_human
from pvp_hitl.envs.novice_env import NoviceEnv
from pvp_hitl.run.policy import load_policy
from pvp_hitl.run.verify import warn
from pvp_hitl.run.video import EpisodeVideo
from pvp_hitl.tasks import make_task


def evaluate_run(run: str | Path, *, which: str = "final", episodes: int = 20, seeds: str = "test",
                 human: str = "none", video: str | None = None, allow_edited: bool = False) -> dict[str, Any]:
    """Play ``episodes`` episodes of the run's policy on the ``seeds`` split; returns the mean metrics
    (success rate, return, cost, route completion, takeover rate) and writes ``video`` if given. The run's
    files are verified first (:func:`~pvp_hitl.run.policy.load_policy`); what is unverified goes to stderr."""
    if episodes <= 0:
        raise ValueError(f"--episodes must be positive, got {episodes}")
    if video is not None:
        EpisodeVideo.check_installed()
    policy = load_policy(run, which, allow_edited=allow_edited)
    warn("pvp-hitl eval", policy.warnings)
    task = make_task(policy.config.task, render_mode="rgb_array" if video or human in ("keyboard", "gamepad")
                     else None, **(policy.config.task_options or {}))
    env = NoviceEnv(task, resolve_human(human, task, seed=policy.config.seed), seeds=seeds)
    writer = EpisodeVideo(video) if video is not None else None
    totals = {"success_rate": 0.0, "episodic_return": 0.0, "episodic_cost": 0.0, "route_completion": 0.0}
    steps = takeovers = done = 0
    stopped_by = None
    try:
        for episode in range(episodes):
            obs, _ = env.reset()
            if writer is not None:
                writer.new_episode()
            t = 0
            ret = cost = 0.0
            while True:
                obs, _, terminated, truncated, info = env.step(policy(obs))
                steps += 1
                takeovers += info["intervene"]
                ret, cost = ret + info["reward"], cost + info["cost"]
                t += 1
                if writer is not None:
                    writer.add(task.render(), episode=episode + 1, step=t, takeover=bool(info["intervene"]))
                if terminated or truncated:
                    break
            totals["episodic_return"] += ret
            totals["episodic_cost"] += cost
            totals["success_rate"] += float(info["success"])
            totals["route_completion"] += float(info["route_completion"])
            done += 1
    except StopRequested as stop:  # a person's Esc, close button, lost window: keep the episodes done
        stopped_by = stop.stopped_by
    finally:
        if writer is not None:
            writer.close()
        env.close()
    if writer is not None:
        writer.check_drawn()
    result: dict[str, Any] = {k: v / done if done else None for k, v in totals.items()}
    result.update(run=str(run), which=which, seeds=seeds, human=human, episodes=done, steps=steps,
                  takeover_rate=takeovers / max(steps, 1))
    if stopped_by is not None:  # the totals above are of the episodes done; steps include the one cut
        result["stopped_by"] = stopped_by
    if video is not None:
        result["video"] = str(video)
    return result
