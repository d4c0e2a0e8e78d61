"""The simulated human's parameters, declared once (docs/design.md, "The human model").

:class:`HumanParams` is what a run's ``[human]`` table, the ``pvp-hitl`` flags, sweep ids and the
report read: the reaction delay, the error rate ε, the miss rate κ, the release count, the device
profile, and the imperfections of issues #30/#31: noisy actions, bursty inattention (lapses), fatigue,
no brake and the authors' density takeover rule. :meth:`HumanParams.check` validates them and names the
bad value; :meth:`HumanParams.check_task` the ones that depend on the task's action space.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

from human_models.profiles import PROFILES

PROFILE_NAMES: tuple[str, ...] = tuple(PROFILES)
ACTION_NOISES: tuple[str, ...] = ("none", "gaussian", "teacher")
TAKEOVER_RULES: tuple[str, ...] = ("oracle", "density")
DENSITY_THRESHOLD = 0.05  # the authors' FakeHumanEnv: takeover when the density is below 1 - free_level (0.95)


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


def check_real(name: str, value: Any, minimum: float, *, strict: bool = False) -> float:
    """``value`` as a finite float ≥ ``minimum`` (> with ``strict``), or ValueError naming ``name``."""
    bad = isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value)
    if bad or value < minimum or (strict and value == minimum):
        raise ValueError(f"{name} must be a finite number {'>' if strict else '>='} {minimum}, got {value!r}")
    return float(value)


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """``value`` if it is one of ``choices``, or ValueError naming ``name`` and the value."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


@dataclass
class HumanParams:
    """Parameters of :class:`~human_models.SimulatedHuman`.

    Attributes:
        delay: reaction delay d ≥ 0 in steps (a noticed violation at t starts a takeover at t + d).
        epsilon: ε ∈ [0, 1], probability that an action taken in control violates (appendix D).
        kappa: κ ∈ [0, 1], probability that a violating novice proposal is missed (appendix D).
        release_after: consecutive acceptable novice proposals before the human releases (≥ 1).
        profile: device profile of continuous actions: "" (none), "keyboard", "gamepad" or "wheel".
        action_noise: the human's own action noise (continuous tasks): "none"; "gaussian", the expert's
            action plus N(0, σ²) per axis, clipped to the action space; "teacher", a draw from the
            expert's own Gaussian (``distribution(state)``; a deterministic expert's std is σ), clipped.
        action_sigma: σ ≥ 0 of "gaussian" noise, and the declared std of a deterministic expert for
            "teacher" noise and the "density" rule.
        lapse_length: L ≥ 1; 1: misses are i.i.d. draws of κ. L > 1: misses come in lapses, a
            two-state Markov chain over steps with P(lapsed) = κ and mean lapse length L (needs
            L ≥ 1/(1 − κ), the mean run of i.i.d. misses, unless κ is 0 or 1 throughout).
        kappa_end, epsilon_end, delay_end: fatigue: κ, ε and the delay move linearly from their start
            values at the run's first step to these at its last (None: constant).
        no_brake: the human's throttle / acceleration component is max(0, ·) (a device without brake).
        takeover_rule: "oracle" (triggers are violations C(s, a_n) = 1) or "density" (the authors'
            simulated human: a trigger is a novice action whose density under the expert's Gaussian is
            below ``density_threshold``; decided afresh every step).
        density_threshold: the "density" rule's threshold (> 0).
    """

    delay: int = 0
    epsilon: float = 0.0
    kappa: float = 0.0
    release_after: int = 1
    profile: str = ""
    action_noise: str = "none"
    action_sigma: float = 0.0
    lapse_length: float = 1.0
    kappa_end: float | None = None
    epsilon_end: float | None = None
    delay_end: int | None = None
    no_brake: bool = False
    takeover_rule: str = "oracle"
    density_threshold: float = DENSITY_THRESHOLD

    def check(self, prefix: str = "") -> HumanParams:
        """Validate every field (errors name ``prefix + field`` and the value); returns ``self``."""
        check_count(f"{prefix}delay", self.delay, 0)
        check_probability(f"{prefix}epsilon", self.epsilon)
        check_probability(f"{prefix}kappa", self.kappa)
        check_count(f"{prefix}release_after", self.release_after, 1)
        if self.profile not in ("", None, *PROFILE_NAMES):
            names = ", ".join(PROFILE_NAMES)
            raise ValueError(f"{prefix}profile must be one of {names} or empty, got {self.profile!r}")
        check_choice(f"{prefix}action_noise", self.action_noise, ACTION_NOISES)
        check_real(f"{prefix}action_sigma", self.action_sigma, 0.0)
        check_real(f"{prefix}lapse_length", self.lapse_length, 1.0)
        for name in ("kappa_end", "epsilon_end"):
            if getattr(self, name) is not None:
                check_probability(f"{prefix}{name}", getattr(self, name))
        if self.delay_end is not None:
            check_count(f"{prefix}delay_end", self.delay_end, 0)
        if not isinstance(self.no_brake, bool):
            raise ValueError(f"{prefix}no_brake must be true or false, got {self.no_brake!r}")
        check_choice(f"{prefix}takeover_rule", self.takeover_rule, TAKEOVER_RULES)
        check_real(f"{prefix}density_threshold", self.density_threshold, 0.0, strict=True)
        return self

    def check_combinations(self, prefix: str = "") -> HumanParams:
        """Refuse the combinations that cannot be (lapses too short for κ, the density rule with a delay or
        a release count, parameters that would have no effect); after :meth:`check`. Returns ``self``.
        A sweep checks them on whole combinations only, so that its axes may vary them one at a time."""
        kappas = (self.kappa, self.kappa if self.kappa_end is None else self.kappa_end)
        top = max(kappas)
        if self.lapse_length > 1 and 0 < top and not (min(kappas) == 1):
            if top == 1:
                raise ValueError(f"{prefix}lapse_length {self.lapse_length!r} with kappa moving to 1: lapses of a "
                                 "finite mean length cannot give a miss rate near 1 (keep kappa below 1)")
            if self.lapse_length < 1 / (1 - top):
                raise ValueError(f"{prefix}lapse_length {self.lapse_length!r} is shorter than 1/(1 - kappa) = "
                                 f"{1 / (1 - top):.4g} at kappa {top!r}, the mean run of i.i.d. misses: give 1 "
                                 "(i.i.d. misses) or at least that")
        if self.takeover_rule == "density":
            for name, default in (("delay", 0), ("delay_end", None), ("release_after", 1)):
                if getattr(self, name) not in (default, 0):
                    raise ValueError(f"{prefix}{name} {getattr(self, name)!r}: takeover_rule 'density' decides "
                                     f"afresh every step (no delay, release_after 1)")
        elif self.density_threshold != DENSITY_THRESHOLD:
            raise ValueError(f"{prefix}density_threshold {self.density_threshold!r} applies to takeover_rule "
                             "'density' only")
        if self.action_sigma and self.action_noise == "none" and self.takeover_rule == "oracle":
            raise ValueError(f"{prefix}action_sigma {self.action_sigma!r} applies to action_noise 'gaussian' or "
                             "'teacher' or to takeover_rule 'density' only")
        return self

    def check_task(self, task_id: str, discrete: bool, throttle_axis: int | None, prefix: str = "") -> None:
        """Refuse what the task's action space cannot take (``task_id`` is named in the error)."""
        continuous = {"profile": bool(self.profile), "action_noise": self.action_noise != "none",
                      "no_brake": self.no_brake, "takeover_rule": self.takeover_rule != "oracle"}
        for name, used in continuous.items():
            if used and discrete:
                raise ValueError(f"{prefix}{name}: {name} {getattr(self, name)!r} applies to continuous actions; "
                                 f"task {task_id!r} is discrete")
        if self.no_brake and throttle_axis is None:
            raise ValueError(f"{prefix}no_brake: task {task_id!r} declares no throttle axis (Task.throttle_axis)")

    @property
    def fatigued(self) -> bool:
        """True if any parameter moves over the run (kappa_end, epsilon_end or delay_end is set)."""
        return any(getattr(self, n) is not None for n in ("kappa_end", "epsilon_end", "delay_end"))

    def simulated_kwargs(self) -> dict[str, Any]:
        """The keywords of :class:`~human_models.SimulatedHuman` (``profile`` None when empty)."""
        kwargs = {name: getattr(self, name) for name in PARAM_NAMES}
        kwargs["profile"] = kwargs["profile"] or None
        return kwargs


#: The field names of :class:`HumanParams`, in order.
PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(HumanParams))
#: The numeric ones (a sweep's report draws the bound against them).
NUMERIC_PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(HumanParams)
                                             if not {"str", "bool"} & {t.strip() for t in str(f.type).split("|")})
