"""The simulated human's parameters, declared once (docs/design.md, "The human model").

:class:`HumanParams` is what a run's ``[human]`` table, the ``pvp-hitl`` flags, sweep ids and the
report read: the reaction delay, the error rate ε, the miss rate κ, the release count, the device
profile, and the imperfections of issues #30/#31: noisy actions, bursty inattention (lapses), fatigue,
no brake and the authors' density takeover rule. :meth:`HumanParams.check` validates them and names the
bad value; :meth:`HumanParams.check_task` the ones that depend on the task's action space.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from human_models.param_spec import Choice, Count, Flag, ParamSpec, Probability, Real, param, param_specs
from human_models.profiles import PROFILES

PROFILE_NAMES: tuple[str, ...] = tuple(PROFILES)
ACTION_NOISES: tuple[str, ...] = ("none", "gaussian", "teacher")
TAKEOVER_RULES: tuple[str, ...] = ("oracle", "density")
DENSITY_THRESHOLD = 0.05  # the authors' FakeHumanEnv: takeover when the density is below 1 - free_level (0.95)


@dataclass
class HumanParams:
    """Parameters of :class:`~human_models.SimulatedHuman`. Each field is declared once, with
    :func:`~human_models.param_spec.param`: its flag's help, its sweep-id abbreviation and its rule.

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

    delay: int = param(0, help="reaction delay in steps", abbrev="delay", rule=Count(0), in_old_ids=True)
    epsilon: float = param(0.0, help="error rate ε in [0, 1]", abbrev="eps", rule=Probability(), in_old_ids=True)
    kappa: float = param(0.0, help="miss rate κ in [0, 1]", abbrev="kappa", rule=Probability(), in_old_ids=True)
    release_after: int = param(1, help="acceptable novice steps before the human releases", abbrev="rel",
                               rule=Count(1), in_old_ids=True)
    profile: str = param("", help="device profile (continuous tasks)", abbrev="prof",
                         rule=Choice(PROFILE_NAMES, empty=True), in_old_ids=True)
    action_noise: str = param("none", help="the human's action noise (continuous tasks): gaussian = expert + "
                              "N(0, σ²), teacher = a draw from the expert's Gaussian", abbrev="noise",
                              rule=Choice(ACTION_NOISES))
    action_sigma: float = param(0.0, help="σ of gaussian noise; a deterministic expert's declared std for "
                                "teacher noise and the density rule", abbrev="sig", rule=Real(0.0))
    lapse_length: float = param(1.0, help="mean lapse length L >= 1 in steps; 1 = i.i.d. misses", abbrev="lapse",
                                rule=Real(1.0))
    kappa_end: float | None = param(None, help="fatigue: κ at the run's last step (default: κ throughout)",
                                    abbrev="kapend", rule=Probability())
    epsilon_end: float | None = param(None, help="fatigue: ε at the run's last step (default: ε throughout)",
                                      abbrev="epsend", rule=Probability())
    delay_end: int | None = param(None, help="fatigue: the delay at the run's last step (default: the delay)",
                                  abbrev="delend", rule=Count(0))
    no_brake: bool = param(False, help="the human never brakes: throttle max(0, ·) (continuous tasks with a "
                           "throttle axis)", abbrev="nobrake", rule=Flag())
    takeover_rule: str = param("oracle", help="oracle: take over on violations; density: when the expert's density "
                               "at the novice's action is below --density-threshold", abbrev="rule",
                               rule=Choice(TAKEOVER_RULES))
    density_threshold: float = param(DENSITY_THRESHOLD, help="the density rule's threshold", abbrev="dens",
                                     rule=Real(0.0, strict=True))

    def check(self, prefix: str = "") -> HumanParams:
        """Validate every field by its declared rule (errors name ``prefix + field`` and the value); returns
        ``self``."""
        for spec in PARAMS:
            spec.check(getattr(self, spec.name), prefix)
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


#: The declaration of every field of :class:`HumanParams`, in order (flags, sweep ids and checks read it).
PARAMS: tuple[ParamSpec, ...] = param_specs(HumanParams)
#: The field names of :class:`HumanParams`, in order.
PARAM_NAMES: tuple[str, ...] = tuple(spec.name for spec in PARAMS)
#: The numeric ones (a sweep's report draws the bound against them).
NUMERIC_PARAM_NAMES: tuple[str, ...] = tuple(spec.name for spec in PARAMS
                                             if isinstance(spec.rule, Count | Probability | Real))
