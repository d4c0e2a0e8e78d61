"""Demonstrators: a human in control at every step, for behaviour cloning's data (paper §5.1, Table 1).

``bc`` collects N demonstration steps with the human driving alone, then trains offline
(:mod:`pvp_hitl.learners.imitation`). A simulated human's demonstrations are its own actions in
control: the (profiled) expert's, violating with probability ε.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from human_models.profiles import make_profile
from human_models.protocol import Decision, Human, HumanBase
from human_models.simulated import SimulatedHuman


class SimulatedDemonstrator(HumanBase):
    """A simulated human driving alone (bc's demonstrations): in control at every step, each action
    a violating one with probability ε (when one exists), otherwise the expert's action through the
    device profile — the simulated human's own action model while it is in control."""

    def __init__(self, human: SimulatedHuman, seed: int | None) -> None:
        self.expert, self.oracle, self.epsilon = human.expert, human.oracle, human.epsilon
        self._profile = make_profile(human.profile_name)
        self._seed = seed
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None) -> None:
        if seed is not None:
            self._rng = np.random.default_rng([seed, 0 if self._seed is None else self._seed])
        if self._profile is not None:
            self._profile.reset()

    def get_rng_state(self) -> dict:
        return self._rng.bit_generator.state

    def set_rng_state(self, state: dict) -> None:
        self._rng.bit_generator.state = state

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        if self.epsilon > 0 and self._rng.random() < self.epsilon:
            bad = self.oracle.violating_action(state, self._rng)
            if bad is not None:
                return Decision(True, bad)
        action = self.expert(state)
        return Decision(True, action if self._profile is None else self._profile(action, self._rng))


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


def make_demonstrator(human: Any, seed: int | None = None) -> Any:
    """bc's human: the configured human, taking over at every step."""
    return SimulatedDemonstrator(human, seed) if isinstance(human, SimulatedHuman) else AlwaysIntervene(human)
