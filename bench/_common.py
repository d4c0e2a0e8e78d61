"""Shared helpers of the ``bench/`` scripts: interleaved timing, paired ratios, tables, JSON.

Every benchmark here runs all its contenders in the same process on the same machine and
interleaves them round by round (the order rotates each round), so that the load of a shared
machine hits every contender alike. A contender's rate is the median over rounds; a ratio is the
median over rounds of the ratio measured *within* a round (paired), for wall-clock and for
process CPU time (single-threaded torch: CPU time ≈ the work done, whatever else runs).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import torch

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"


def setup_torch() -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)


def timed(fn: Callable[[], int]) -> tuple[float, float, int]:
    """Run ``fn`` (it returns how many units of work it did); returns (wall s, CPU s, units)."""
    w, c = time.perf_counter(), time.process_time()
    n = fn()
    return time.perf_counter() - w, time.process_time() - c, n


def time_evaluations(trainer) -> list[float]:
    """Wrap ``trainer.evaluator.evaluate`` so that its wall and CPU seconds add up in the returned ``[wall, cpu]``
    (an evaluation is not part of the training loop a bench times)."""
    spent = [0.0, 0.0]
    evaluate = trainer.evaluator.evaluate

    def timed_evaluate(*args, **kwargs):
        w, c = time.perf_counter(), time.process_time()
        rows = evaluate(*args, **kwargs)
        spent[0] += time.perf_counter() - w
        spent[1] += time.process_time() - c
        return rows

    trainer.evaluator.evaluate = timed_evaluate
    return spent


def interleave(contenders: dict[str, Callable[[], int]], rounds: int, log: bool = True) -> dict[str, list[dict]]:
    """Run each contender once per round, rotating the order; per round and contender: rates."""
    names = list(contenders)
    out: dict[str, list[dict]] = {n: [] for n in names}
    for r in range(rounds):
        order = names[r % len(names):] + names[: r % len(names)]
        for name in order:
            wall, cpu, n = timed(contenders[name])
            out[name].append({"wall_rate": n / wall, "cpu_rate": n / max(cpu, 1e-9), "units": n, "wall_s": wall})
            if log:
                print(f"  round {r + 1}/{rounds} {name:22s} {n / wall:10.1f}/s wall {n / max(cpu, 1e-9):10.1f}/s cpu",
                      file=sys.stderr, flush=True)
    return out


def summarize(runs: dict[str, list[dict]], baselines: dict[str, str]) -> dict[str, dict]:
    """Median rates per contender and paired ratios against ``baselines[name]`` (if any)."""
    summary = {}
    for name, rs in runs.items():
        row = {"wall_rate": statistics.median(r["wall_rate"] for r in rs),
               "cpu_rate": statistics.median(r["cpu_rate"] for r in rs), "rounds": rs}
        base = baselines.get(name)
        if base is not None:
            for key in ("wall", "cpu"):
                ratios = [a[f"{key}_rate"] / b[f"{key}_rate"] for a, b in zip(rs, runs[base], strict=True)]
                row[f"{key}_ratio"] = statistics.median(ratios)
                row[f"{key}_ratio_min"] = min(ratios)
            row["vs"] = base
        summary[name] = row
    return summary


def print_table(title: str, summary: dict[str, dict], unit: str) -> None:
    print(f"\n{title}")
    head = f"{'contender':24s} {unit + ' (wall)':>16s} {unit + ' (cpu)':>16s}"
    print(f"{head} {'ratio wall':>11s} {'ratio cpu':>10s}  vs")
    for name, row in summary.items():
        rw = f"{row['wall_ratio']:.2f}x" if "wall_ratio" in row else ""
        rc = f"{row['cpu_ratio']:.2f}x" if "cpu_ratio" in row else ""
        print(f"{name:24s} {row['wall_rate']:16.1f} {row['cpu_rate']:16.1f} {rw:>11s} {rc:>10s}  {row.get('vs', '')}")


def print_rows(title: str, columns: Sequence[tuple[str, int]], rows: Iterable[Sequence[str]]) -> None:
    """Print ``title`` after a blank line, then a fixed-width table: ``columns`` are (header, width) pairs, ``rows``
    the formatted cells; the first column is left-aligned, the others right-aligned."""
    print(f"\n{title}")
    for cells in [[header for header, _ in columns], *rows]:
        print(" ".join(f"{cell:{'<' if i == 0 else '>'}{width}s}"
                       for i, (cell, (_, width)) in enumerate(zip(cells, columns, strict=True))))


def cpu_model() -> str:
    """The CPU's model name with its family and model numbers (:func:`runlog.cpu.cpu_model`)."""
    from runlog.cpu import cpu_model as model

    return model()


def machine() -> dict:
    import numpy as np

    info = {"python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__,
            "threads": torch.get_num_threads(), "cpus": os.cpu_count(), "platform": platform.platform(),
            "loadavg_start": os.getloadavg()}
    try:
        import stable_baselines3

        info["stable_baselines3"] = stable_baselines3.__version__
    except ImportError:
        pass
    return info


def write_json(name: str, payload: dict, info: dict) -> Path:
    """Write ``bench/results/<name>.json``; ``info`` is :func:`machine` taken when the run started."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    payload = {"machine": {**info, "loadavg_end": os.getloadavg()}, "argv": sys.argv, **payload}
    path.write_text(json.dumps(payload, indent=2, default=float))
    return path


def synthetic_transitions(n: int, discrete: bool, seed: int = 0, episode_len: int = 300, takeover_len: int = 10,
                          human_rate: float = 0.3):
    """``n`` shared-control transitions shaped like highway (35 floats, 2-d actions) or MiniGrid
    (7×7×3 uint8 maps, 7 actions): episodes of ``episode_len`` steps whose observations chain
    (``next_obs`` of a step is the ``obs`` of the next), takeovers of mean length ``takeover_len``
    covering about ``human_rate`` of the steps, ``a = a_h`` while taken over and ``a_n`` otherwise.
    Yields keyword dicts for ``ReplayBuffer.add``."""
    import numpy as np

    rng = np.random.default_rng(seed)

    def obs():
        if discrete:
            return rng.integers(0, 11, (7, 7, 3), dtype=np.uint8)
        return rng.uniform(-1, 1, 35).astype(np.float32)

    def act():
        return int(rng.integers(7)) if discrete else rng.uniform(-1, 1, 2).astype(np.float32)

    p_end = 1.0 / takeover_len
    p_start = p_end * human_rate / (1 - human_rate)
    o, t, intervening = obs(), 0, False
    for _ in range(n):
        was = intervening
        intervening = (rng.random() >= p_end) if was else (rng.random() < p_start)
        nxt = obs()
        t += 1
        done = t >= episode_len
        a_n, a_h = act(), act()
        yield {"obs": o, "next_obs": nxt, "action_novice": a_n, "action_human": a_h,
               "action": a_h if intervening else a_n, "reward": float(rng.normal()), "done": False,
               "intervene": intervening, "takeover_start": intervening and not was}
        if done:
            o, t, intervening = obs(), 0, False
        else:
            o = nxt


class Clock:
    """Accumulates wall and CPU seconds per part; nested parts are charged to the outermost one only."""

    def __init__(self) -> None:
        self.wall: dict[str, float] = defaultdict(float)
        self.cpu: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._depth = 0

    def wrap(self, obj: Any, name: str, part: str) -> None:
        fn = getattr(obj, name)

        def timed(*args: Any, **kwargs: Any) -> Any:
            if self._depth:
                return fn(*args, **kwargs)
            self._depth += 1
            w, c = time.perf_counter(), time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self._depth -= 1
                self.wall[part] += time.perf_counter() - w
                self.cpu[part] += time.thread_time() - c
                self.calls[part] += 1

        setattr(obj, name, timed)


def teacher_of(run_dir: Path) -> str:
    """Whom the simulated human of the run in ``run_dir`` follows: its task's ``teacher`` option (MetaDrive;
    the option's default where ``config.toml`` sets none), else the class of the task's expert."""
    import inspect
    import tomllib

    from pvp_hitl.tasks import make_task, task_class

    cfg = tomllib.loads((Path(run_dir) / "config.toml").read_text())
    options = cfg.get("task_options", {})
    param = inspect.signature(task_class(cfg["task"]).__init__).parameters.get("teacher")
    if param is not None:
        return str(options.get("teacher", param.default))
    task = make_task(cfg["task"], **options)
    try:
        return type(task.expert).__name__
    finally:
        getattr(task, "close", lambda: None)()


def record_provenance(run_dir: Path, *, label: str, experiment: str, **extra: Any) -> Path:
    """Write the finished run's ``provenance.json`` (:mod:`runlog.provenance`): this script's command line as
    run from the repository's root, the commit, the human of its ``config.toml``, its teacher
    (:func:`teacher_of`) and the date. ``{commit}`` in ``label`` is replaced by the commit."""
    import shlex
    from datetime import UTC, datetime

    from runlog.provenance import git_commit, write_provenance

    script = Path(sys.argv[0]).resolve()
    where = script.relative_to(ROOT) if script.is_relative_to(ROOT) else script
    commit = git_commit(ROOT)
    return write_provenance(run_dir, label=label.replace("{commit}", commit), command=shlex.join(
        ["python", str(where), *sys.argv[1:]]), commit=commit, commit_source="recorded", teacher=teacher_of(run_dir),
        experiment=experiment, date=datetime.now(UTC).isoformat(timespec="seconds"), **extra)


def run_timed(trainer) -> tuple[dict, float, float, float]:
    """``trainer.run()`` timed: (summary, wall s, this thread's CPU s, CPU s of the evaluation task's simulator
    child process, 0 without one), then both tasks closed."""
    import psutil

    child = getattr(getattr(trainer.eval_task, "_sim", None), "proc", None)
    child_cpu0 = sum(psutil.Process(child.pid).cpu_times()[:2]) if child is not None else 0.0
    w, c = time.perf_counter(), time.thread_time()
    summary = trainer.run()
    wall, cpu = time.perf_counter() - w, time.thread_time() - c
    child_cpu = sum(psutil.Process(child.pid).cpu_times()[:2]) - child_cpu0 if child is not None else 0.0
    trainer.task.close()
    trainer.eval_task.close()
    return summary, wall, cpu, child_cpu
