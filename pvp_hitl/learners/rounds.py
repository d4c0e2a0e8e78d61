"""HG-DAgger's and IWR's round protocol (Kelly et al., 2019; Mandlekar et al., 2020; the paper's
baselines, §5.1): a BC warm start on demonstrations, then rounds of human-gated collection, each
followed by retraining on the aggregate data set.

It runs inside the ordinary training loop, with no second loop:

* the human is :class:`~human_models.WarmStartHuman`: during the first ``warmup_steps`` steps it demonstrates (in
  control at every step, as bc's demonstrator), afterwards it is the configured human-gated human;
* the learner takes no gradient step within a round: :meth:`Learner.updates_at` (the protocol's
  schedule of gradient steps, default "``gradient_steps`` from ``learning_starts`` on") returns 0
  except at a round end — the end of the warm start, of each round and of the run — where it returns
  ⌈``round_epochs`` · |D| / batch⌉ for the aggregate D (what the replay buffer holds: the human steps
  for HG-DAgger, every step for IWR), all taken before the next environment step. The policy is
  retrained warm (fine-tuned from the previous round's weights, as the original HG-DAgger code).

With ``rounds`` = R, ``round_steps`` = L and ``warmup_steps`` = W (default L; L defaults to
``steps`` / (R + 1)), the round ends are W, W + L, ..., W + R·L and ``steps``; the paper's setting is
R = 5, L = 5,000 (``steps`` = 30,000 with the warm start as long as a round).
"""

from __future__ import annotations

import math

from pvp_hitl.config import LearnerConfig

ROUND_EPOCHS = 20  # passes over the aggregate at each round end (bc's offline budget)


def round_schedule(cfg: LearnerConfig, total_steps: int) -> tuple[int, int]:
    """``(warmup_steps, round_steps)`` of a run of ``total_steps`` (see the module doc)."""
    for name in ("rounds", "round_steps", "warmup_steps", "round_epochs"):
        value = getattr(cfg, name)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value <= 0):
            raise ValueError(f"learner.{name} must be a positive integer, got {value!r}")
    length = cfg.round_steps or max(total_steps // (cfg.rounds + 1), 1)
    return (cfg.warmup_steps or length), length


def round_ends(cfg: LearnerConfig, total_steps: int) -> frozenset[int]:
    """The steps after which the learner retrains: the warm start's end, each round's end, the run's end."""
    warmup, length = round_schedule(cfg, total_steps)
    ends = {warmup + k * length for k in range(cfg.rounds + 1)}
    return frozenset({e for e in ends if e <= total_steps} | {total_steps})


def retrain_steps(cfg: LearnerConfig, n_data: int) -> int:
    """Gradient steps of one retraining on ``n_data`` transitions: ⌈round_epochs · n / batch⌉."""
    epochs = cfg.round_epochs or ROUND_EPOCHS
    return math.ceil(epochs * n_data / cfg.batch_size)
