"""The simulated human's parameters, declared once (docs/design.md, "The human model").

:class:`HumanParams` is what a run's ``[human]`` table, the ``pvp-hitl`` flags, sweep ids and the
report read: the reaction delay, the error rate ε, the miss rate κ, the release count and the device
profile. :meth:`HumanParams.check` validates them and names the bad value.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

from human_models.profiles import PROFILES

PROFILE_NAMES: tuple[str, ...] = tuple(PROFILES)


def check_probability(name: str, value: Any) -> float:
    """``value`` as a float in [0, 1], or ValueError naming ``name`` and the value."""
    if isinstance(value, bool) or not isinstance(value, Real) or math.isnan(value) or not 0 <= value <= 1:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
    return float(value)


def check_count(name: str, value: Any, minimum: int) -> int:
    """``value`` as an int ≥ ``minimum``, or ValueError naming ``name`` and the value."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


@dataclass
class HumanParams:
    """Parameters of :class:`~human_models.SimulatedHuman`.

    Attributes:
        delay: reaction delay d ≥ 0 in steps (a noticed violation at t starts a takeover at t + d).
        epsilon: ε ∈ [0, 1], probability that an action taken in control violates (appendix D).
        kappa: κ ∈ [0, 1], probability that a violating novice proposal is missed (appendix D).
        release_after: consecutive acceptable novice proposals before the human releases (≥ 1).
        profile: device profile of continuous actions: "" (none), "keyboard", "gamepad" or "wheel".
    """

    delay: int = 0
    epsilon: float = 0.0
    kappa: float = 0.0
    release_after: int = 1
    profile: str = ""

    def check(self, prefix: str = "") -> HumanParams:
        """Validate every field (errors name ``prefix + field`` and the value); returns ``self``."""
        check_count(f"{prefix}delay", self.delay, 0)
        check_probability(f"{prefix}epsilon", self.epsilon)
        check_probability(f"{prefix}kappa", self.kappa)
        check_count(f"{prefix}release_after", self.release_after, 1)
        if self.profile not in ("", None, *PROFILE_NAMES):
            names = ", ".join(PROFILE_NAMES)
            raise ValueError(f"{prefix}profile must be one of {names} or empty, got {self.profile!r}")
        return self

    def simulated_kwargs(self) -> dict[str, Any]:
        """The keywords of :class:`~human_models.SimulatedHuman` (``profile`` None when empty)."""
        kwargs = {name: getattr(self, name) for name in PARAM_NAMES}
        kwargs["profile"] = kwargs["profile"] or None
        return kwargs


#: The field names of :class:`HumanParams`, in order.
PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(HumanParams))
