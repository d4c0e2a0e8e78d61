"""The policy of a Stable-Baselines3 baseline run (``--algo sac|ppo``): its ``model.zip``, as SB3 saves it.

:func:`~pvp_hitl.run.external.run_sb3` saves the trained model with SB3's own ``model.save`` as
``model.zip``, which ``PPO.load`` / ``SAC.load`` read as they read any SB3 model; ``weights.pt`` (the
policy's state dict, sealed in ``summary.json``) and ``best.pt`` stay beside it. :func:`sb3_learner` loads
the zip and puts the verified weights of ``weights.pt`` or ``best.pt`` into it (they must have the zip's
names and shapes), so that :func:`~pvp_hitl.run.policy.load_policy` and ``pvp-hitl eval`` read a baseline
run as they read any other.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

MODEL = "model.zip"


def sb3_class(algo: str) -> Any:
    """SB3's class of ``algo`` (``sac`` or ``ppo``); ValueError naming the extra when SB3 is missing."""
    try:
        from stable_baselines3 import PPO, SAC
    except ImportError as err:
        raise ValueError("--algo sac|ppo needs the baselines extra: pip install 'pvp-hitl[baselines]'") from err
    return {"ppo": PPO, "sac": SAC}[algo]


class SB3Learner:
    """An SB3 model behind the learner's ``act`` (all that a :class:`~pvp_hitl.run.policy.Policy` calls)."""

    def __init__(self, model: Any, discrete: bool) -> None:
        self.model, self.discrete = model, discrete

    def act(self, obs: Any, explore: bool = False, step: int = 0) -> Any:
        action = self.model.predict(np.asarray(obs), deterministic=not explore)[0]
        return int(action) if self.discrete else action


def sb3_learner(run_dir: Path, algo: str, weights: dict[str, torch.Tensor], source: Path,
                discrete: bool) -> SB3Learner:
    """The run's ``model.zip`` with ``weights`` (from ``source``, already verified) in its policy."""
    path = Path(run_dir) / MODEL
    if not path.exists():
        raise ValueError(f"{run_dir} has no {MODEL} (SB3 baseline runs save one since issue 34; train it again)")
    from pvp_hitl.run.policy import copy_weights

    model = sb3_class(algo).load(path, device="cpu")
    copy_weights(dict(model.policy.state_dict(keep_vars=True)), weights, source)
    return SB3Learner(model, discrete)


__all__ = ["MODEL", "SB3Learner", "sb3_class", "sb3_learner"]
