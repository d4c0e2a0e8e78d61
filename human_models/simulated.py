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
"""

from __future__ import annotations

from typing import Any

import numpy as np

from human_models.params import PARAM_NAMES, HumanParams, check_count, check_probability
from human_models.profiles import Profile, make_profile
from human_models.protocol import Decision, Expert, HumanBase, ViolationOracle


class SimulatedHuman(HumanBase):
    """A parametric human: reaction delay, action error rate ε, intervention miss rate κ.

    Args:
        expert: the task's expert policy, ``expert(state) -> action``.
        oracle: the task's violation oracle ``C(s, a)`` with ``violating_action``.
        delay: reaction delay d ≥ 0 in steps.
        epsilon: ε ∈ [0, 1], probability that an action taken in control violates.
        kappa: κ ∈ [0, 1], probability that a triggering violation is missed.
        release_after: number of consecutive acceptable novice proposals before releasing (≥ 1).
        profile: device profile for continuous actions: "keyboard", "gamepad", "wheel" or None.
        seed: seed of the human's random generator.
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
    ) -> None:
        self.expert = expert
        self.oracle = oracle
        self.delay = check_count("delay", delay, 0)
        self.epsilon = check_probability("epsilon", epsilon)
        self.kappa = check_probability("kappa", kappa)
        self.release_after = check_count("release_after", release_after, 1)
        self.profile_name = profile or None
        self._profile: Profile | None = make_profile(profile)
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self._clear()

    @property
    def params(self) -> HumanParams:
        """The parameters, as written to a run's ``[human]`` table."""
        return HumanParams(self.delay, self.epsilon, self.kappa, self.release_after, self.profile_name or "")

    def _clear(self) -> None:
        self._t = 0
        self._in_control = False
        self._streak = 0
        self._pending: int | None = None
        if self._profile is not None:
            self._profile.reset()

    def reset(self, *, seed: int | None = None) -> None:
        """Start an episode; ``seed`` re-seeds the generator (combined with the construction seed,
        so two humans with different seeds differ on the same episodes), otherwise its stream
        continues."""
        if seed is not None:
            self._rng = np.random.default_rng([seed, 0 if self._seed is None else self._seed])
        self._clear()

    def get_rng_state(self) -> dict:
        """The generator's state (with :meth:`set_rng_state`, what a checkpoint between episodes needs)."""
        return self._rng.bit_generator.state

    def set_rng_state(self, state: dict) -> None:
        self._rng.bit_generator.state = state

    @property
    def in_control(self) -> bool:
        return self._in_control

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        """One step of the human model (see the module docstring for the exact rules)."""
        t = self._t
        self._t += 1
        violation = self.oracle(state, novice_action)
        noticed = violation and self._pending is None and self._rng.random() >= self.kappa
        if self._in_control:
            if violation:
                self._streak = 0
                self._in_control = noticed  # a missed violation slips through and ends the takeover
            else:
                self._streak += 1
                self._in_control = self._streak < self.release_after
        elif noticed:
            self._pending = t + self.delay
        if not self._in_control and self._pending is not None and self._pending <= t:
            self._pending = None
            self._in_control = True
            self._streak = 0
        return Decision(self._in_control, self._human_action(state), violation)

    def _human_action(self, state: Any) -> Any:
        if self._in_control and self.epsilon > 0 and self._rng.random() < self.epsilon:
            bad = self.oracle.violating_action(state, self._rng)
            if bad is not None:
                return bad
        action = self.expert(state)
        if self._profile is not None:
            action = self._profile(action, self._rng)
        return action


def make_simulated_human(task: Any, **params: Any) -> SimulatedHuman:
    """A :class:`SimulatedHuman` for ``task`` — any object with ``expert`` and ``oracle`` attributes,
    such as ``pvp_hitl.make_task("minigrid-empty")``. ``params`` are SimulatedHuman's keywords.
    """
    if isinstance(task, str):
        raise TypeError(
            f"make_simulated_human takes a task object, not the id {task!r}: "
            f"use make_simulated_human(pvp_hitl.make_task({task!r}), ...)"
        )
    unknown = set(params) - {*PARAM_NAMES, "seed"}
    if unknown:
        raise TypeError(f"unknown simulated-human parameter(s): {', '.join(sorted(unknown))}")
    if params.get("profile") and getattr(task, "discrete", False):
        raise ValueError(
            f"profile {params['profile']!r} applies to continuous actions; task "
            f"{getattr(task, 'id', task)!r} is discrete"
        )
    return SimulatedHuman(task.expert, task.oracle, **params)
