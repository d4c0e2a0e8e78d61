"""The parametric simulated human (docs/design.md, "The human model").

At step t the human sees the novice's proposal ``a_n`` and the state ``s``. Every violating
proposal (``C(s, a_n) = 1``) is *noticed* with probability 1 − κ and missed with probability κ, one
draw per violating step (Assumption D.2 of the paper, made operational):

1. **In control.** A noticed violation keeps the human in control; a missed one slips through:
   the human lets the novice act at this step and the takeover ends. Acceptable proposals
   (``C(s, a_n) = 0``) are counted; after ``release_after`` consecutive ones the human hands
   control back at this very step.
2. **Out of control.** A noticed violation at step t schedules a takeover that begins at step
   ``t + delay``; while one is pending, further violations draw nothing and pass (the human is
   still reacting). With ``delay = 0`` the takeover begins at the violating step itself, so
   P(I = 0 | C(s, a_n) = 1) = κ exactly; a delay adds misses the parameter κ does not count.
3. **Act.** In control, each action is a violating one (drawn by the oracle among the violating
   actions, when one exists) with probability ε, otherwise the expert's action passed through the
   device profile. Out of control the human still proposes the (profiled) expert action, so
   ``C(s, a_h)`` exists at every step; ε applies only to actions taken in control.

The first step of a takeover always stays in control (the release count starts the step after).
All randomness comes from one ``numpy`` generator seeded by ``seed``: the same seed gives the same
decisions.

**Imperfections** (issues #30/#31; every one off by default, :class:`~human_models.params.HumanParams`):

* **Noisy actions** (``action_noise``, ``action_sigma``): the intended action is the expert's plus
  Gaussian noise, or a draw from the expert's own Gaussian (:mod:`human_models.actions`), at every
  step (in control or not), before the profile.
* **Lapses** (``lapse_length`` L > 1): instead of one κ draw per violating step, an attentive / lapsed
  Markov chain advances at every step (one draw; :class:`~human_models.attention.Lapses`), P(lapsed)
  = κ, mean lapse L steps. A trigger while lapsed is missed, while attentive noticed (a pending
  takeover still lets it pass). The chain runs on across episodes; a seeded ``reset`` restarts it.
* **Fatigue** (``kappa_end``, ``epsilon_end``, ``delay_end``): at the run's global step g (the
  :class:`~human_models.attention.Clock`, one tick per ``act``) κ, ε and the delay are their
  :class:`~human_models.attention.Ramp` values, linear from the start value at g = 0 to the end value
  at g = ``horizon`` − 1 (the run's steps); the delay rounded half up, taken at the noticing step.
* **No brake**: every ``a_h`` has its throttle component max(0, ·).
* **Takeover rule** ``"density"``: the trigger is not C(s, a_n) but "the expert's Gaussian density at
  a_n is below ``density_threshold``" (the authors' ``FakeHumanEnv``). The rules above then run with
  this trigger; the density rule refuses a delay and ``release_after`` > 1, so it reduces to
  I_t = trigger_t · (1 − miss_t): decided afresh every step, the miss by κ or a lapse.
  ``Decision.violation_novice`` stays the oracle's C(s, a_n) (the log's label).

The generator's draws are those of the original human when every imperfection is off, so a default
human's log is unchanged. A fatigued or lapsing human's checkpoint state holds its clock and lapse
state beside the generator's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from human_models.actions import ActionModel, check_declared_std, density_below
from human_models.attention import Clock, Lapses, Ramp
from human_models.params import PARAM_NAMES, HumanParams
from human_models.protocol import Decision, Expert, HumanBase, ViolationOracle


class SimulatedHuman(HumanBase):
    """A parametric human: reaction delay, action error rate ε, intervention miss rate κ, and the
    imperfections of :class:`~human_models.params.HumanParams` (the module docstring has the rules).

    Args:
        expert: the task's expert policy, ``expert(state) -> action``.
        oracle: the task's violation oracle ``C(s, a)`` with ``violating_action``.
        delay: reaction delay d ≥ 0 in steps.
        epsilon: ε ∈ [0, 1], probability that an action taken in control violates.
        kappa: κ ∈ [0, 1], probability that a triggering violation is missed.
        release_after: number of consecutive acceptable novice proposals before releasing (≥ 1).
        profile: device profile for continuous actions: "keyboard", "gamepad", "wheel" or None.
        seed: seed of the human's random generator.
        bounds: the continuous action space's ``(low, high)`` (noisy actions are clipped to it).
        throttle_axis: the task's throttle index (``no_brake``).
        horizon: the run's step budget (the fatigue ramps end at step ``horizon − 1``).
        **imperfections: the other fields of :class:`~human_models.params.HumanParams`.
    """

    def __init__(
        self,
        expert: Expert,
        oracle: ViolationOracle,
        *,
        delay: int = 0,
        epsilon: float = 0.0,
        kappa: float = 0.0,
        release_after: int = 1,
        profile: str | None = None,
        seed: int | None = None,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        throttle_axis: int | None = None,
        horizon: int | None = None,
        **imperfections: Any,
    ) -> None:
        unknown = set(imperfections) - set(PARAM_NAMES)
        if unknown:
            raise TypeError(f"unknown simulated-human parameter(s): {', '.join(sorted(unknown))}")
        params = HumanParams(delay=delay, epsilon=epsilon, kappa=kappa, release_after=release_after,
                             profile=profile or "", **imperfections).check().check_combinations()
        self.expert = expert
        self.oracle = oracle
        self.delay, self.epsilon, self.kappa, self.release_after = delay, float(epsilon), float(kappa), release_after
        self.profile_name = profile or None
        self._params = params
        self._kappa = Ramp(params.kappa, params.kappa_end, horizon)
        self._epsilon = Ramp(params.epsilon, params.epsilon_end, horizon)
        self._delay = Ramp(params.delay, params.delay_end, horizon)
        self._lapses = Lapses(params.lapse_length) if params.lapse_length > 1 else None
        self._density = params.takeover_rule == "density"
        if self._density and bounds is None:
            raise ValueError("takeover_rule 'density' needs a continuous task")
        if self._density:
            check_declared_std(expert, params.action_sigma, "takeover_rule 'density'")
        self.actions = ActionModel(expert, oracle, params, bounds=bounds, throttle_axis=throttle_axis)
        self.clock = Clock()
        self.horizon = horizon
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self._clear()

    @property
    def params(self) -> HumanParams:
        """The parameters, as written to a run's ``[human]`` table."""
        return self._params

    @property
    def _stateful(self) -> bool:
        """Whether the checkpoint needs more than the generator (the clock, the lapse state)."""
        return self._params.fatigued or self._lapses is not None

    def _clear(self) -> None:
        self._t = 0
        self._in_control = False
        self._streak = 0
        self._pending: int | None = None
        self.actions.reset()

    def reset(self, *, seed: int | None = None) -> None:
        """Start an episode; ``seed`` re-seeds the generator (combined with the construction seed,
        so two humans with different seeds differ on the same episodes) and restarts the lapse chain,
        otherwise both continue."""
        if seed is not None:
            self._rng = np.random.default_rng([seed, 0 if self._seed is None else self._seed])
            if self._lapses is not None:
                self._lapses.lapsed = None
        self._clear()

    def get_rng_state(self) -> dict:
        """The generator's state, with the clock and the lapse state for a fatigued or lapsing human (with
        :meth:`set_rng_state`, what a checkpoint between episodes needs)."""
        if not self._stateful:
            return self._rng.bit_generator.state
        return {"rng": self._rng.bit_generator.state, "clock": self.clock.step,
                "lapsed": None if self._lapses is None else self._lapses.lapsed}

    def set_rng_state(self, state: dict) -> None:
        if "rng" not in state:  # the generator alone (a human without clock or lapses, or an older checkpoint)
            self._rng.bit_generator.state = state
            return
        self._rng.bit_generator.state = state["rng"]
        self.clock.step = int(state["clock"])
        if self._lapses is not None:
            self._lapses.lapsed = state["lapsed"]

    @property
    def in_control(self) -> bool:
        return self._in_control

    def kappa_at(self, step: int) -> float:
        """κ at global step ``step`` (fatigue)."""
        return self._kappa.at(step)

    def epsilon_at(self, step: int) -> float:
        """ε at global step ``step`` (fatigue)."""
        return self._epsilon.at(step)

    def delay_at(self, step: int) -> int:
        """The reaction delay at global step ``step`` (fatigue; rounded half up)."""
        return self._delay.steps_at(step)

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        """One step of the human model (see the module docstring for the exact rules)."""
        t = self._t
        self._t += 1
        g = self.clock.tick()
        violation = self.oracle(state, novice_action)
        p = self._params
        trigger = density_below(self.expert, state, novice_action, p.action_sigma, p.density_threshold) \
            if self._density else violation
        kappa = self._kappa.at(g)
        if self._lapses is None:  # i.i.d. misses: one draw per trigger while nothing is pending
            noticed = trigger and self._pending is None and self._rng.random() >= kappa
        else:
            lapsed = self._lapses.step(self._rng, kappa)
            noticed = trigger and self._pending is None and not lapsed
        if self._in_control:
            if trigger:
                self._streak = 0
                self._in_control = noticed  # a missed violation slips through and ends the takeover
            else:
                self._streak += 1
                self._in_control = self._streak < self.release_after
        elif noticed:
            self._pending = t + self._delay.steps_at(g)
        if not self._in_control and self._pending is not None and self._pending <= t:
            self._pending = None
            self._in_control = True
            self._streak = 0
        action = self.actions(state, self._rng, self._epsilon.at(g) if self._in_control else 0.0)
        return Decision(self._in_control, action, violation)


def make_simulated_human(task: Any, **params: Any) -> SimulatedHuman:
    """A :class:`SimulatedHuman` for ``task`` — any object with ``expert`` and ``oracle`` attributes,
    such as ``pvp_hitl.make_task("minigrid-empty")``. ``params`` are SimulatedHuman's keywords
    (:class:`~human_models.params.HumanParams` fields, ``seed``, ``horizon``); the action bounds and
    the throttle axis come from the task.
    """
    if isinstance(task, str):
        raise TypeError(
            f"make_simulated_human takes a task object, not the id {task!r}: "
            f"use make_simulated_human(pvp_hitl.make_task({task!r}), ...)"
        )
    unknown = set(params) - {*PARAM_NAMES, "seed", "horizon"}
    if unknown:
        raise TypeError(f"unknown simulated-human parameter(s): {', '.join(sorted(unknown))}")
    discrete = getattr(task, "discrete", False)
    throttle_axis = getattr(task, "throttle_axis", None)
    fields = {k: v for k, v in params.items() if k in PARAM_NAMES}
    HumanParams(**{**fields, "profile": fields.get("profile") or ""}).check_task(
        getattr(task, "id", repr(task)), discrete, throttle_axis)
    space = getattr(task, "action_space", None)
    bounds = None if discrete or space is None else (space.low, space.high)
    return SimulatedHuman(task.expert, task.oracle, bounds=bounds, throttle_axis=throttle_axis, **params)
