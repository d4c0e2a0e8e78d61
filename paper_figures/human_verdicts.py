"""The rule of the imperfect-human study's verdicts (issue #31): PVP against the best baseline, per human setting.

A *baseline* (:func:`is_baseline`) is a method other than PVP that learns from the human; the *best* of a setting
(:func:`best_baseline`) is the one with the highest mean test success among those with 2 seeds or more (a verdict
needs 2); the *interactive* ones leave out :data:`DEMONSTRATIONS_ONLY` (BC: all its data is the human's).
:func:`verdict` compares two sets of per-seed scores: "better" / "worse" when PVP's 95 % percentile-bootstrap
interval over seeds lies above / below the other's, "tied" when they overlap, "n/a" with fewer than 2 seeds on a
side. Used by :mod:`paper_figures.human_sweep` (the study's own hyper-parameters) and
:mod:`paper_figures.human_tuned` (hyper-parameters chosen per human on validation).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from paper_figures import _common as c

PVP = "pvp"
LABELS = {"pvp": "PVP", "hg-dagger": "HG-DAgger", "iwr": "IWR", "haco": "HACO", "bc": "BC", "td3": "TD3",
          "dqn": "DQN"}
#: baselines that learn from the human's demonstrations alone (all their data human), not from takeovers
DEMONSTRATIONS_ONLY = ("bc",)


def is_baseline(algo: str, uses_human: bool) -> bool:
    """A baseline of the verdicts: a method other than PVP (or its variants) that learns from the human."""
    return uses_human and not algo.startswith("pvp") and algo != "expert"


def verdict(pvp: Sequence[float], baseline: Sequence[float]) -> str:
    """``"better"`` / ``"worse"`` when PVP's 95 % bootstrap interval over seeds lies above / below the
    baseline's, ``"tied"`` when they overlap, ``"n/a"`` with fewer than 2 seeds on a side."""
    a, b = c.finite(pvp), c.finite(baseline)
    return "n/a" if min(len(a), len(b)) < 2 else c.compare(a, b)


def best_baseline(scores: Mapping[str, Sequence[float]]) -> str | None:
    """The baseline of ``scores`` (algo -> its per-seed test successes) with the highest mean among those with 2
    seeds or more, any of them when none has 2; None when there is none."""
    seeded = [a for a in sorted(scores) if len(c.finite(scores[a])) >= 2]
    return max(seeded or sorted(scores), key=lambda a: float(np.mean(c.finite(scores[a])))) if scores else None


__all__ = ["DEMONSTRATIONS_ONLY", "LABELS", "PVP", "best_baseline", "is_baseline", "verdict"]
