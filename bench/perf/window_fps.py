"""The frame rate of a person's window during a run (issue #33): while the novice learns, while it is evaluated
in the training process, and over the whole run; for this checkout and, with ``--before DIR``, another one.

A real window on a virtual X display (Xvfb). MiniGrid: a background xdotool presses Enter (approve) every
``--key-every`` seconds, as a person keeps answering; highway: no key (the novice drives, the device paces
the run to its rate). Every draw of the window is a ``pygame.display.flip``: the bench counts those, so
it measures any version of the device alike. Each contender runs in its own process, its code from its
tree (``PYTHONPATH``); the contenders alternate round by round on one X server. Per contender: frames
per second and the longest time without a frame while the learner's updates ran, while the final
in-process evaluation (``eval.workers = 0``) ran, and over the steps (countdowns and episode-end holds
included: they redraw at ~60 Hz).

    python bench/perf/window_fps.py [--task highway|minigrid-empty] [--steps 200] [--learning-starts 50]
        [--eval-episodes 2] [--before DIR] [--rate HZ] [--rounds 1]

``--rate HZ`` adds a contender "after@HZ": this checkout with ``human.rate = HZ`` (to compare with an old
device's own default rate). Needs Xvfb and xdotool (``apt-get install xvfb xdotool``). Prints the table
with the CPU model and the load average; writes bench/results/window_fps_<task>.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve()
ROOT = HERE.parents[2]
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT / "tests" / "human_models" / "devices"))
from _common import cpu_model, machine, write_json  # noqa: E402
from xsession import Xvfb  # noqa: E402  (the tests' virtual display)


def _keys(display: str, every: float, stop: threading.Event) -> None:
    env = {**os.environ, "DISPLAY": display}
    while not stop.wait(every):
        subprocess.run(["xdotool", "key", "Return"], env=env, check=False)


def _rate(spans: list[tuple[float, float]], frames: list[float]) -> tuple[float | None, float | None]:
    """Frames per second inside ``spans`` and the longest time (ms) without a frame in any of them."""
    total = sum(b - a for a, b in spans)
    if not total:
        return None, None
    inside, longest = 0, 0.0
    for a, b in spans:
        times = [t for t in frames if a <= t <= b]
        inside += len(times)
        edges = [a, *times, b]
        longest = max(longest, *(y - x for x, y in zip(edges, edges[1:], strict=False)))
    return inside / total, 1000 * longest


def measure(args: argparse.Namespace) -> dict:
    """In a contender's process: one person run, its frames and phases."""
    import pygame
    import torch

    from human_models.devices.keyboard import KeyboardHuman
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import Trainer

    torch.set_num_threads(1)
    torch.manual_seed(0)
    frames: list[float] = []
    flip = pygame.display.flip

    def counted_flip() -> None:
        flip()
        frames.append(time.perf_counter())

    pygame.display.flip = counted_flip
    human = {"kind": "keyboard", **({} if args.rate is None else {"rate": args.rate})}
    cfg = RunConfig.from_dict({"task": args.task, "algo": "pvp", "steps": args.steps, "seed": 0, "human": human,
                               "learner": {"learning_starts": args.learning_starts},
                               "eval": {"every": 0, "episodes": args.eval_episodes, "workers": 0},
                               "run": {"progress": False}})
    trainer = Trainer(cfg, Path(args.out) / f"run-{time.time_ns()}")
    learning: list[tuple[float, float]] = []
    evaluating: list[tuple[float, float]] = []
    ends: list[float] = []

    def timed(method: str, spans: list[tuple[float, float]] | None) -> None:
        inner = getattr(trainer, method)

        def wrapper(*a, **k):
            start = time.perf_counter()
            out = inner(*a, **k)
            if spans is not None:
                spans.append((start, time.perf_counter()))
            else:
                ends.append(time.perf_counter())
            return out

        setattr(trainer, method, wrapper)

    timed("learn", learning)
    timed("_evaluate", evaluating)
    timed("after_step", None)
    stop = threading.Event()
    presser = threading.Thread(target=_keys, args=(os.environ["DISPLAY"], args.key_every, stop), daemon=True)
    if trainer.task.discrete:
        presser.start()
    try:
        start = time.perf_counter()
        trainer.run()
        wall = time.perf_counter() - start
    finally:
        stop.set()
        trainer.human.close()
    learning_from = learning[args.learning_starts:]  # the learn() calls once the learner updates
    steps_phase = [(start, ends[-1])]
    row = {"steps": args.steps, "wall_s": wall, "device_default_rate":
           KeyboardHuman.__init__.__kwdefaults__.get("fps"), "rate": args.rate,
           "learning_s": sum(b - a for a, b in learning_from), "evaluation_s": sum(b - a for a, b in evaluating)}
    for name, spans in (("learning", learning_from), ("evaluation", evaluating), ("steps", steps_phase)):
        row[f"fps_{name}"], row[f"longest_gap_{name}_ms"] = _rate(spans, frames)
    return row


def commit(tree: Path) -> str:
    """The tree's commit, ``+dirty`` when it has changes."""
    head = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    dirty = subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    return head.stdout.strip() + ("+dirty" if dirty else "")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", default="highway")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--learning-starts", type=int, default=50)
    p.add_argument("--eval-episodes", type=int, default=2)
    p.add_argument("--key-every", type=float, default=0.03, help="MiniGrid: seconds between the scripted Enter presses")
    p.add_argument("--rate", type=float, help="also this checkout with human.rate = HZ (contender after@HZ)")
    p.add_argument("--before", type=Path, help="the tree of the code to compare with (a worktree of an old commit)")
    p.add_argument("--rounds", type=int, default=1)
    p.add_argument("--out", default="/tmp/window_fps", help="scratch directory for the runs")
    p.add_argument("--measure", type=Path, help=argparse.SUPPRESS)  # in a contender's process: write its row here
    args = p.parse_args()
    if args.measure is not None:
        args.measure.write_text(json.dumps(measure(args)))
        return
    contenders = ([("before", args.before.resolve(), None)] if args.before else []) + [("after", ROOT, None)]
    if args.rate is not None:
        contenders.append((f"after@{args.rate:g}", ROOT, args.rate))
    common = ["--task", args.task, "--steps", str(args.steps), "--learning-starts", str(args.learning_starts),
              "--eval-episodes", str(args.eval_episodes), "--key-every", str(args.key_every), "--out", args.out]
    info = machine()
    server = Xvfb()
    env = {k: v for k, v in os.environ.items() if k != "SDL_VIDEODRIVER"}
    rows = []
    try:
        for r in range(args.rounds):
            for name, tree, rate in contenders[r % len(contenders):] + contenders[:r % len(contenders)]:
                with tempfile.NamedTemporaryFile(suffix=".json") as f:
                    extra = [] if rate is None else ["--rate", str(rate)]
                    subprocess.run([sys.executable, str(HERE), *common, *extra, "--measure", f.name], check=True,
                                   env={**env, "DISPLAY": server.display, "PYTHONPATH": str(tree)}, cwd=tree)
                    rows.append({"contender": name, "round": r + 1, "tree": str(tree), "commit": commit(tree),
                                 "loadavg": os.getloadavg(), **json.loads(Path(f.name).read_text())})
                print(f"  round {r + 1} {name}: done", file=sys.stderr, flush=True)
    finally:
        server.stop()
    cpu = cpu_model()
    print(f"window frame rate, {args.task}, {args.steps} steps, learning from step {args.learning_starts}, final "
          f"evaluation {args.eval_episodes} episodes per split in-process (CPU: {cpu}; load average at start "
          f"{info['loadavg_start'][0]:.1f})")
    head = ("contender", "commit", "rate", "fps learning", "gap ms", "fps eval", "gap ms", "fps steps", "gap ms")
    print(" | ".join(head))

    def num(v: float | None, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    for r in rows:
        rate = r["rate"] if r["rate"] is not None else r["device_default_rate"]
        print(" | ".join([r["contender"], r["commit"], num(rate, "g"),
                          *(f"{num(r[f'fps_{k}'], '.1f')} | {num(r[f'longest_gap_{k}_ms'], '.0f')}"
                            for k in ("learning", "evaluation", "steps"))]))
    path = write_json(f"window_fps_{args.task}", {"rows": rows, "cpu": cpu}, info)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
