"""bf16 against fp32 learning results (``learner.precision``, docs/design.md "The batched engine"):
the same seeds trained as one batched group per precision, final and validation-selected test success.

    python bench/experiments/bf16_learning.py --task minigrid-tworoom --steps 1000
    python bench/experiments/bf16_learning.py --task highway --steps 3000 --seeds 0 1 2

Runs go to ``bench/results/bf16-learning/<task>-<precision>-<steps>/s<seed>`` (a finished run is not
run again). PVP with a perfect simulated human (ε = κ = 0); evaluations every ``steps / 4`` on
``--episodes`` test episodes. Writes ``bench/results/bf16-learning-<task>-<steps>.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _common import RESULTS, machine, setup_torch, write_json  # noqa: E402

from pvp_hitl.config import RunConfig  # noqa: E402
from pvp_hitl.run.batched import train_group  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="minigrid-tworoom")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=20)
    args = p.parse_args()
    setup_torch()
    info = machine()
    out: dict = {}
    for precision in ("fp32", "bf16"):
        root = RESULTS / "bf16-learning" / f"{args.task}-{precision}-{args.steps}"
        cfgs = [RunConfig.from_dict({"task": args.task, "algo": "pvp", "steps": args.steps, "seed": s,
                                     "human": {"epsilon": 0.0, "kappa": 0.0}, "learner": {"precision": precision},
                                     "eval": {"every": args.steps // 4, "episodes": args.episodes},
                                     "run": {"progress": False}}) for s in args.seeds]
        dirs = [root / f"s{s}" for s in args.seeds]
        todo = [(c, d) for c, d in zip(cfgs, dirs, strict=True) if not (d / "summary.json").exists()]
        start = time.perf_counter()
        if todo:
            for r in train_group([c for c, _ in todo], [d for _, d in todo]):
                if not isinstance(r, dict):
                    raise r
        wall = time.perf_counter() - start
        runs = [json.loads((d / "summary.json").read_text()) for d in dirs]
        rows = [{"seed": s, "final_success": r["final_eval"]["success_rate"],
                 "best_success": (r["best_eval"] or {}).get("success_rate"),
                 "final_route_completion": r["final_eval"].get("route_completion"),
                 "intervention_rate": r["intervention_rate"]} for s, r in zip(args.seeds, runs, strict=True)]
        out[precision] = {"runs": rows, "wall_s": wall,
                          "median_final_success": statistics.median(x["final_success"] for x in rows),
                          "mean_final_success": statistics.mean(x["final_success"] for x in rows)}
        print(f"{args.task} {precision}: final test success per seed "
              f"{[x['final_success'] for x in rows]} (best on validation {[x['best_success'] for x in rows]}), "
              f"group wall {wall:.0f} s", flush=True)
    path = write_json(f"bf16-learning-{args.task}-{args.steps}", {"args": vars(args), "results": out}, info)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
