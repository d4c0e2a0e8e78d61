"""The frame rate of a person's window while the novice learns (issue #33): before (the window drew only when
asked to act) and after (it also redraws between gradient steps, :meth:`DeviceHuman.idle`).

A real window on a virtual X display (Xvfb); a background xdotool presses Enter (MiniGrid: approve) every
``--key-every`` seconds, as a person would keep answering, or nothing (highway: the novice drives, the
device paces the run to ``human.rate``). Per variant: the frames drawn per second while the learner's
updates ran, the longest time the window went without a frame then, and the same over the whole run.

    python bench/window_fps.py [--task minigrid-empty|highway] [--steps 300] [--learning-starts 260]

Needs Xvfb and xdotool (``apt-get install xvfb xdotool``). Prints the table with the CPU model; writes
bench/results/window_fps_<task>.json.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "human_models" / "devices"))
from _common import cpu_model, machine, setup_torch, write_json  # noqa: E402
from xsession import Xvfb  # noqa: E402  (the tests' virtual display)


def _keys(display: str, every: float, stop: threading.Event) -> None:
    env = {**os.environ, "DISPLAY": display}
    while not stop.wait(every):
        subprocess.run(["xdotool", "key", "Return"], env=env, check=False)


def measure(task: str, steps: int, learning_starts: int, redraw: bool, key_every: float, out: Path,
            rate: float | None = None) -> dict:
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import Trainer

    cfg = RunConfig.from_dict({"task": task, "algo": "pvp", "steps": steps, "seed": 0,
                               "human": {"kind": "keyboard", **({} if rate is None else {"rate": rate})},
                               "learner": {"learning_starts": learning_starts},
                               "eval": {"every": 0, "episodes": 1}, "run": {"progress": False}})
    trainer = Trainer(cfg, out)
    window = trainer.human.window
    if not redraw:
        trainer._idle = lambda: None  # before: no frame between the act() calls
    spans: list[tuple[float, float]] = []
    learn = trainer._learn

    def timed_learn() -> None:
        start = time.perf_counter()
        learn()
        if trainer.counters["step"] >= learning_starts:
            spans.append((start, time.perf_counter()))

    trainer._learn = timed_learn
    stop = threading.Event()
    presser = threading.Thread(target=_keys, args=(os.environ["DISPLAY"], key_every, stop), daemon=True)
    if trainer.task.discrete:
        presser.start()
    try:
        start = time.perf_counter()
        trainer.run()
        wall = time.perf_counter() - start
    finally:
        stop.set()
        trainer.human.close()
    frames = list(window.frame_times)
    in_learning = [t for t in frames if any(a <= t <= b for a, b in spans)]
    learning_time = sum(b - a for a, b in spans)
    gaps = []  # the longest time without a frame while each update span ran (from its start)
    for a, b in spans:
        inside = [a, *[t for t in frames if a <= t <= b], b]
        gaps.append(max(y - x for x, y in zip(inside, inside[1:], strict=False)))
    return {"redraw": redraw, "steps": steps, "wall_s": wall, "learning_s": learning_time,
            "fps_while_learning": len(in_learning) / learning_time if learning_time else None,
            "longest_gap_while_learning_ms": 1000 * max(gaps) if gaps else None,
            "fps_whole_run": len(frames) / wall, "learning_share": learning_time / wall}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", default="minigrid-empty")
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--learning-starts", type=int, default=260)
    p.add_argument("--key-every", type=float, default=0.03, help="seconds between the scripted Enter presses")
    p.add_argument("--rate", type=float, help="highway: the device's steps per second (default: the device's, 5)")
    p.add_argument("--out", default="/tmp/window_fps", help="scratch directory for the runs")
    args = p.parse_args()
    setup_torch()
    os.environ.pop("SDL_VIDEODRIVER", None)
    server = Xvfb()
    os.environ["DISPLAY"] = server.display
    info = machine()
    rows = []
    try:
        for redraw in (False, True):
            out = Path(args.out) / f"{args.task}-{'after' if redraw else 'before'}-{time.time_ns()}"
            rows.append(measure(args.task, args.steps, args.learning_starts, redraw, args.key_every, out, args.rate))
    finally:
        server.stop()
    print(f"window frame rate, {args.task}, {args.steps} steps, learning from step {args.learning_starts} "
          f"(CPU: {cpu_model()})")
    print(f"{'variant':<34} {'fps learning':>12} {'longest gap ms':>15} {'fps run':>8} {'learning share':>15}")
    for r in rows:
        name = "after: redraw between updates" if r["redraw"] else "before: draws only in act()"
        fps = "-" if r["fps_while_learning"] is None else f"{r['fps_while_learning']:.1f}"
        gap = "-" if r["longest_gap_while_learning_ms"] is None else f"{r['longest_gap_while_learning_ms']:.0f}"
        print(f"{name:<34} {fps:>12} {gap:>15} {r['fps_whole_run']:>8.1f} {r['learning_share']:>15.0%}")
    path = write_json(f"window_fps_{args.task}", {"rows": rows, "cpu": cpu_model()}, info)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
