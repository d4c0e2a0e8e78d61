"""Demonstrators: a human in control at every step, for behaviour cloning's data (paper §5.1, Table 1).

``bc`` collects N demonstration steps with the human driving alone, then trains offline
(:mod:`pvp_hitl.learners.imitation`). A simulated human's demonstrations are its own actions in
control: the (profiled, noisy, no-brake) expert's, violating with probability ε (at the step's
fatigue level: the demonstrator ticks the human's clock). HG-DAgger and IWR start with such
demonstrations: :class:`WarmStartHuman` is the demonstrator for a warm start, then the human
(:mod:`pvp_hitl.learners.rounds`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from human_models.actions import ActionModel
from human_models.protocol import Decision, Human, HumanBase
from human_models.simulated import SimulatedHuman


class SimulatedDemonstrator(HumanBase):
    """A simulated human driving alone (bc's demonstrations): in control at every step, each action
    a violating one with probability ε (when one exists), otherwise the expert's action through the
    noise, the device profile and no-brake — the simulated human's own action model in control
    (:class:`~human_models.actions.ActionModel`). It shares the human's clock, so ε follows the human's
    fatigue over the demonstrations and a human-gated phase after them continues the same ramp."""

    def __init__(self, human: SimulatedHuman, seed: int | None) -> None:
        self.human, self.expert, self.oracle, self.epsilon = human, human.expert, human.oracle, human.epsilon
        self._actions = ActionModel(human.expert, human.oracle, human.params, bounds=human.actions.bounds,
                                    throttle_axis=human.actions.throttle_axis)
        self._seed = seed
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None) -> None:
        if seed is not None:
            self._rng = np.random.default_rng([seed, 0 if self._seed is None else self._seed])
        self._actions.reset()

    def get_rng_state(self) -> dict:
        if not self.human.params.fatigued:
            return self._rng.bit_generator.state
        return {"rng": self._rng.bit_generator.state, "clock": self.human.clock.step}

    def set_rng_state(self, state: dict) -> None:
        if "rng" not in state:
            self._rng.bit_generator.state = state
            return
        self._rng.bit_generator.state = state["rng"]
        self.human.clock.step = int(state["clock"])

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        epsilon = self.human.epsilon_at(self.human.clock.tick())
        return Decision(True, self._actions(state, self._rng, epsilon))


class AlwaysIntervene(HumanBase):
    """Any other human (a real device) demonstrating: its action is applied at every step."""

    def __init__(self, human: Human) -> None:
        self.human = human

    def bind(self, task: Any) -> None:
        self.human.bind(task)

    def reset(self, *, seed: int | None = None) -> None:
        self.human.reset(seed=seed)

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        return Decision(True, self.human.act(observation, novice_action, state).action)

    def close(self) -> None:
        self.human.close()


class WarmStartHuman(HumanBase):
    """The configured ``human`` after ``warmup_steps`` steps of ``demonstrator`` (in control at every
    step): the BC warm start's demonstrations, then human-gated collection (HG-DAgger's and IWR's round
    protocol). Its random state (for a checkpoint) holds both humans' and the step count."""

    def __init__(self, human: Human, demonstrator: Human, warmup_steps: int) -> None:
        self.human, self.demonstrator, self.warmup_steps = human, demonstrator, warmup_steps
        self.oracle = human.oracle
        self.steps = 0

    def bind(self, task: Any) -> None:
        self.human.bind(task)

    def close(self) -> None:
        self.human.close()

    def reset(self, *, seed: int | None = None) -> None:
        self.human.reset(seed=seed)
        self.demonstrator.reset(seed=seed)

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        self.steps += 1
        who = self.demonstrator if self.steps <= self.warmup_steps else self.human
        return who.act(observation, novice_action, state)

    def get_rng_state(self) -> dict | None:
        return {"steps": self.steps, "human": self.human.get_rng_state(),
                "demonstrator": self.demonstrator.get_rng_state()}

    def set_rng_state(self, state: dict) -> None:
        self.steps = int(state["steps"])
        for name in ("human", "demonstrator"):
            if state[name] is not None:
                getattr(self, name).set_rng_state(state[name])


def make_demonstrator(human: Any, seed: int | None = None) -> Any:
    """bc's human: the configured human, taking over at every step."""
    return SimulatedDemonstrator(human, seed) if isinstance(human, SimulatedHuman) else AlwaysIntervene(human)
