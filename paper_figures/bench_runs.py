"""The committed benchmark runs that the paper figures show beside their own (``bench/results``): the
MetaDrive PVP runs of ``bench/metadrive_pvp.py`` and the learning benchmark's runs of ``bench/learning.py``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.runs import test_rows

BENCH_DIR = Path(__file__).resolve().parents[1] / "bench" / "results"

#: committed MetaDrive PVP runs of ``bench/metadrive_pvp.py`` (40K steps; run dir -> how it was made)
BENCH_METADRIVE = {
    "metadrive-pvp-s0": "python bench/metadrive_pvp.py --seed 0 --out bench/results/metadrive-pvp-s0 (idm-guard "
                        "teacher, commit f88b2ce)",
    "metadrive-pvp-s1": "python bench/metadrive_pvp.py --seed 1 --out bench/results/metadrive-pvp-s1 (idm-guard "
                        "teacher, commit f88b2ce)",
    "metadrive-pvp-ppo-teacher-s0": "pvp-hitl train --task metadrive --algo pvp --steps 40000 --seed 0, PPO teacher "
                                    "(commit bfb13dd)",
    "metadrive-pvp-v2-s0": "python bench/metadrive_pvp.py --seed 0 --eval-every 0 (idm-guard teacher with the pinned "
                           "escape, the novice without its previous action; commit 442636e)",
    "metadrive-pvp-v2-s1": "python bench/metadrive_pvp.py --seed 1 --eval-every 0 (idm-guard teacher with the pinned "
                           "escape, the novice without its previous action; commit 442636e)",
    "metadrive-pvp-v2-s2": "python bench/metadrive_pvp.py --seed 2 --eval-every 0 (idm-guard teacher with the pinned "
                           "escape, the novice without its previous action; commit 879ec7f, the task code of 442636e)",
    "metadrive-pvp-v2-s3": "python bench/metadrive_pvp.py --seed 3 --eval-every 0 (idm-guard teacher with the pinned "
                           "escape, the novice without its previous action; commit 12575f3, the task code of 442636e; "
                           "alone on the quiet machine: 15 min 50 s)",
    **{f"metadrive-pvp-kb-s{s}": f"python bench/metadrive_pvp.py --seed {s} --eval-every 0 --profile keyboard (v2 "
                                 "teacher; the simulated human on the keyboard profile; commit 96a6b08)"
       for s in (0, 1)},
    **{f"metadrive-pvp-rel5-s{s}": f"python bench/metadrive_pvp.py --seed {s} --eval-every 0 --release-after 5 (v2 "
                                   "teacher; the human releases after 5 acceptable proposals; commit ce6287f)"
       for s in (0, 1)},
}


def _teacher(name: str) -> str:
    if "ppo" in name:
        return "ppo"
    if "-kb-" in name:
        return "idm-guard v2, keyboard"
    if "-rel5-" in name:
        return "idm-guard v2, release after 5"
    return "idm-guard v2" if "-v2-" in name else "idm-guard"


def bench_metadrive_label(name: str) -> str:
    """The curve label of a committed MetaDrive bench run: its teacher (v2: the pinned escape, and the novice
    without its previous action)."""
    return f"pvp bench 40K ({_teacher(name)}{' teacher' if 'ppo' in name else ''})"


#: the committed runs of ``bench/learning.py`` at the learning benchmark's budgets (10K MiniGrid, 30K and 300K
#: highway; 3 seeds except TD3 at 300K): task -> curve label -> (run directories under bench/results/learning, how)
BENCH_LEARNING = {
    "minigrid-tworoom": {
        "pvp bench 10K": ([f"minigrid-tworoom-pvp-s{s}" for s in range(3)], "python bench/learning.py minigrid"),
        "dqn bench 10K": ([f"minigrid-tworoom-dqn-appendix-s{s}" for s in range(3)],
                          "python bench/learning.py minigrid (DQN, appendix schedule)"),
    },
    "highway": {
        "pvp bench 30K": ([f"highway-pvp-30k-s{s}" for s in range(3)], "python bench/learning.py highway"),
        "td3 bench 30K": ([f"highway-td3-30k-s{s}" for s in range(3)], "python bench/learning.py highway"),
        "td3 bench 300K": (["highway-td3-300k-s0"], "python bench/learning.py highway-td3-300k"),
    },
}

#: the committed imitation-baseline runs of ``bench/learning.py highway-hl`` (table_methods only: the paper's
#: main figure compares PVP with RL)
BENCH_HL = {
    "highway": {
        f"{algo} bench 30K": ([f"highway-{algo}-30k-s{s}" for s in range(3)], "python bench/learning.py highway-hl")
        for algo in ("hg-dagger", "iwr", "haco")
    },
}

COLUMNS = ["task", "algo", "seed", "step", "value", "human_rate"]


def _eval_rows(d: Path, task: str, label: str, with_human_rate: bool) -> list[dict]:
    """One curve row per test evaluation in ``d/eval.csv`` (none if the run is not there); ``human_rate`` is the
    whole run's, from ``summary.json``, when asked for."""
    if not (d / "eval.csv").exists():
        return []
    rate = np.nan
    if with_human_rate and (d / "summary.json").exists():
        rate = json.loads((d / "summary.json").read_text()).get("intervention_rate", np.nan)
    return [{"task": task, "algo": label, "seed": d.name, "step": int(r["step"]), "value": float(r["success_rate"]),
             "human_rate": rate} for _, r in test_rows(pd.read_csv(d / "eval.csv")).iterrows()]


def bench_learning_curves() -> pd.DataFrame:
    """Test success per evaluation of the committed learning-benchmark runs, one row per (task, label, run,
    step); ``human_rate`` for PVP's runs."""
    rows = [row for task, groups in BENCH_LEARNING.items() for label, (names, _) in groups.items()
            for name in names
            for row in _eval_rows(BENCH_DIR / "learning" / name, task, label, label.startswith("pvp"))]
    return pd.DataFrame(rows, columns=COLUMNS)


def bench_metadrive_curves() -> pd.DataFrame:
    """Test success per evaluation of the committed MetaDrive bench runs (no human rate: one value per run)."""
    rows = [row for name in BENCH_METADRIVE
            for row in _eval_rows(BENCH_DIR / name, "metadrive", bench_metadrive_label(name), False)]
    return pd.DataFrame(rows, columns=COLUMNS)


def _summary_row(d: Path, name: str, how: str) -> dict | None:
    """The Table-1 columns of one committed run, from its ``summary.json`` (committed runs keep no step log)."""
    if not (d / "summary.json").exists():
        return None
    s = json.loads((d / "summary.json").read_text())
    final = s.get("final_eval") or {}
    return {"run": name, "algo": s["algo"], "seed": s["seed"], "total_data_usage": s["total_steps"],
            "human_data_usage": s["human_steps"], "intervention_rate": s["intervention_rate"],
            "crash_events": s.get("crash_events", np.nan), "total_safety_cost": s["total_safety_cost"],
            "test_episodic_return": final.get("episodic_return"), "test_episodic_cost": final.get("episodic_cost"),
            "test_success_rate": final.get("success_rate"), "source": f"{d.relative_to(BENCH_DIR.parents[1])}: {how}"}


def bench_metadrive_rows() -> pd.DataFrame:
    """The Table-1 columns of the committed MetaDrive bench runs; ``teacher`` and ``source`` say how each was made."""
    rows = [{**row, "teacher": _teacher(name)} for name, how in BENCH_METADRIVE.items()
            if (row := _summary_row(BENCH_DIR / name, name, how)) is not None]
    return pd.DataFrame(rows)


def bench_highway_rows() -> pd.DataFrame:
    """The Table-1 columns of the committed highway learning-benchmark runs (PVP and TD3 of
    :data:`BENCH_LEARNING`, the imitation baselines of :data:`BENCH_HL`); ``label`` is the curve label, e.g.
    ``"hg-dagger bench 30K"``."""
    groups = {**BENCH_LEARNING["highway"], **BENCH_HL["highway"]}
    rows = [{**row, "label": label} for label, (names, how) in groups.items() for name in names
            if (row := _summary_row(BENCH_DIR / "learning" / name, name, how)) is not None]
    return pd.DataFrame(rows)
