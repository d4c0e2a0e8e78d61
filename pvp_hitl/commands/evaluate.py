"""``pvp-hitl eval`` and ``pvp-hitl export``: what a saved run gives (metrics and a video; a Minari dataset)."""

from __future__ import annotations

import argparse
import json
import sys

from pvp_hitl.cli import fail


def eval_main(argv: list[str]) -> int:
    """Evaluate a saved policy: metrics on test or validation seeds, optionally with a human and a video."""
    from pvp_hitl.run.eval_cli import evaluate_run

    p = argparse.ArgumentParser(prog="pvp-hitl eval", description=eval_main.__doc__,
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("run", help="a run directory")
    p.add_argument("--which", choices=["final", "best"], default="final", help="weights.pt or best.pt")
    p.add_argument("--episodes", type=int, default=20, help="episodes to play")
    p.add_argument("--seeds", choices=["test", "val"], default="test", help="the task's seed split")
    p.add_argument("--human", choices=["none", "simulated", "keyboard", "gamepad"], default="none",
                   help="who shares control while evaluating (none: the novice alone)")
    p.add_argument("--video", metavar="OUT.mp4", help="also write an MP4 of the episodes, takeovers marked "
                                                      "(needs the video extra: imageio[ffmpeg])")
    p.add_argument("--allow-edited", action="store_true", help="evaluate, with a warning, a run whose config.toml "
                   "or weights differ from what it recorded (summary.json, or its checkpoint)")
    args = p.parse_args(argv)
    try:
        result = evaluate_run(args.run, which=args.which, episodes=args.episodes, seeds=args.seeds,
                              human=args.human, video=args.video, allow_edited=args.allow_edited)
    except (ValueError, RuntimeError, OSError) as err:
        return fail("eval", err)
    print(json.dumps(result, indent=2))
    if result.get("stopped_by"):
        from pvp_hitl.commands.train import PERSON_STOPS

        print(f"pvp-hitl eval: stopped after {result['episodes']} of {args.episodes} episodes: "
              f"{PERSON_STOPS.get(result['stopped_by'], result['stopped_by'])}; the metrics are of those episodes",
              file=sys.stderr)
        return 0 if result["stopped_by"] in ("human", "window_closed") else 1
    return 0


def export_main(argv: list[str]) -> int:
    """Export a run (trained with run.log_observations = true) as a dataset."""
    p = argparse.ArgumentParser(prog="pvp-hitl export", description=export_main.__doc__)
    p.add_argument("run", help="a run directory")
    p.add_argument("--format", choices=["minari"], default="minari", help="the dataset format (default minari)")
    p.add_argument("--out", required=True, help="the directory the dataset is written under")
    p.add_argument("--id", help="the dataset id (default pvp_hitl/<task>/<run>-v0)")
    args = p.parse_args(argv)
    from pvp_hitl.run.export import export_minari

    try:
        dataset = export_minari(args.run, args.out, dataset_id=args.id)
    except (ValueError, RuntimeError, OSError) as err:
        return fail("export", err)
    print(f"{dataset.spec.dataset_id}: {dataset.total_episodes} episodes, {dataset.total_steps} steps in {args.out}")
    return 0
