"""Table 1 of the paper at a short budget: every method with the same simulated human on one task.

    python bench/experiments/table1.py                                  # highway, 5K steps, seed 0, all methods
    python bench/experiments/table1.py --task minigrid-tworoom --steps 3000 --seeds 0 1 --epsilon 0.05
    python bench/experiments/table1.py --algos pvp haco --workers 2 --eval-episodes 20

Methods (those that apply to the task's action space): the RL baselines (SB3's sac and ppo, td3 /
dqn, sac-lag; task reward, no human), the expert alone (Table 1's "Human Demo."), bc (``--bc-demos``
expert demonstration steps, default ``--steps``), hg-dagger, iwr, haco, haco-no-sp, pvp-sp and pvp,
each with the hyper-parameters of appendix F. Columns, computed by
:func:`analysis.metrics.training_metrics` (mean ± std over seeds): human data usage with the overall
intervention rate, total data usage, total safety cost during training, and the final evaluation's
test episodic return, episodic safety cost and success rate (the final evaluation on the test seeds;
never a maximum over test evaluations — model selection uses the validation seeds, see
``best_eval`` in each run's ``summary.json``).

Runs go to ``bench/results/table1/<task>-<steps>-<human>/<algo>-s<seed>``; a finished run is not
run again and an unfinished one resumes, so a killed benchmark continues where it stopped. Writes
``bench/results/table1.json`` (or ``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

CONTINUOUS = ("sac", "ppo", "td3", "sac-lag", "expert", "bc", "hg-dagger", "iwr", "haco", "haco-no-sp", "pvp-sp",
              "pvp")
DISCRETE = ("ppo", "dqn", "expert", "bc", "hg-dagger", "iwr", "pvp")
COLUMNS = ("human data (rate)", "total data", "train cost", "test return", "test cost", "test success")


def _run(job: dict[str, Any]) -> str:
    from pvp_hitl.config import RunConfig
    from pvp_hitl.run.trainer import resume, train

    out = Path(job["out"])
    if not (out / "summary.json").exists():
        if (out / "config.toml").exists():
            resume(out)
        else:
            learner = {"bc_demo_steps": job["bc_demos"]} if job["algo"] == "bc" else {}
            cfg = RunConfig.from_dict({"task": job["task"], "algo": job["algo"], "steps": job["steps"],
                                       "seed": job["seed"], "human": job["human"], "learner": learner,
                                       "eval": {"every": 0, "episodes": job["eval_episodes"]},
                                       "run": {"progress": False}})
            train(cfg, out)
    return str(out)


def _clean(x: Any) -> Any:
    """NaN -> None (strict JSON), numpy scalars -> Python numbers."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if hasattr(x, "item"):
        x = x.item()
    return None if isinstance(x, float) and math.isnan(x) else x


def _fmt(mean: float, std: float, spec: str) -> str:
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "-"
    text = format(mean, spec)
    return text if std is None or math.isnan(std) else f"{text} ± {format(std, spec)}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="highway")
    p.add_argument("--steps", type=int, default=5000, help="environment steps of every online method")
    p.add_argument("--bc-demos", type=int, help="bc's demonstration steps (default: --steps)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--algos", nargs="+", help="methods to run (default: all that apply to the task)")
    p.add_argument("--epsilon", type=float, default=0.0)
    p.add_argument("--kappa", type=float, default=0.0)
    p.add_argument("--delay", type=int, default=0)
    p.add_argument("--profile", default="", choices=["", "keyboard", "gamepad", "wheel"])
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--json", type=Path, default=ROOT / "bench" / "results" / "table1.json")
    args = p.parse_args(argv)

    from analysis.metrics import metrics_table, training_metrics
    from pvp_hitl.learners.variants import variant
    from pvp_hitl.tasks import task_class

    discrete = task_class(args.task).discrete
    algos = args.algos or list(DISCRETE if discrete else CONTINUOUS)
    for algo in algos:
        variant(algo, discrete)  # a clear error before any run
    human = {"epsilon": args.epsilon, "kappa": args.kappa, "delay": args.delay, "profile": args.profile}
    tag = f"{args.task}-{args.steps}-eps{args.epsilon:g}-kap{args.kappa:g}-d{args.delay}" + \
        (f"-{args.profile}" if args.profile else "")
    bc_demos = args.bc_demos or args.steps
    jobs = [{"task": args.task, "algo": algo, "seed": seed, "steps": args.steps, "bc_demos": bc_demos,
             "human": human, "eval_episodes": args.eval_episodes,
             "out": str(ROOT / "bench" / "results" / "table1" / tag /
                        (f"{algo}{bc_demos}-s{seed}" if algo == "bc" else f"{algo}-s{seed}"))}
            for algo in algos for seed in args.seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        dirs = list(pool.map(_run, jobs))

    runs = [training_metrics(d) for d in dirs]
    for r in runs:
        for m in r["mismatches"]:
            print(f"warning: {r['run']}: {m}")
    table = metrics_table(dirs).set_index("algo")
    rows = []
    print(f"{args.task}: {args.steps} steps (bc: {bc_demos} demonstrations), seeds {args.seeds}, simulated human "
          f"{human}, test = final evaluation on {args.eval_episodes} test episodes")
    print(f"{'method':11s}" + "".join(f"{c:>20s}" for c in COLUMNS))
    for algo in algos:
        t = table.loc[algo]
        m = {k[: -len("_mean")]: t[k] for k in t.index if k.endswith("_mean")}
        s = {k[: -len("_std")]: t[k] for k in t.index if k.endswith("_std")}
        has_human = variant(algo, discrete).human
        human_col = (f"{_fmt(m['human_data_usage'], s['human_data_usage'], '.0f')} "
                     f"({m['intervention_rate']:.2f})") if has_human else "-"
        cells = [human_col, _fmt(m["total_data_usage"], s["total_data_usage"], ".0f"),
                 _fmt(m["total_safety_cost"], s["total_safety_cost"], ".1f"),
                 _fmt(m["test_episodic_return"], s["test_episodic_return"], ".1f"),
                 _fmt(m["test_episodic_cost"], s["test_episodic_cost"], ".2f"),
                 _fmt(m["test_success_rate"], s["test_success_rate"], ".2f")]
        print(f"{algo:11s}" + "".join(f"{c:>20s}" for c in cells))
        rows.append({"algo": algo, "n_runs": int(t["n_runs"]), "mean": m, "std": s})
    report = {"task": args.task, "steps": args.steps, "bc_demo_steps": bc_demos, "seeds": args.seeds,
              "human": human, "eval_episodes": args.eval_episodes, "rows": rows, "runs": runs}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(_clean(report), indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
