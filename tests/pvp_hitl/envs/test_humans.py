"""pvp_hitl/envs/humans.py: every form of human specification resolves to the human it names; a minimal human
gets the lifecycle defaults; anything else is a named error."""

import pytest

from human_models import Decision, HumanBase, HumanParams, NoHuman, SimulatedHuman
from pvp_hitl.config import HumanConfig
from pvp_hitl.envs.humans import as_human, resolve_human
from pvp_hitl.tasks import make_task


@pytest.fixture(scope="module")
def task():
    return make_task("minigrid-empty")


class Minimal:
    """Only reset and act: what a user's own human may have."""

    def reset(self, *, seed=None):
        self.seed = seed

    def act(self, observation, novice_action, state):
        return Decision(True, 0)


@pytest.mark.parametrize("spec", [None, "none"])
def test_none_is_nobody_taking_over(task, spec):
    assert isinstance(resolve_human(spec, task), NoHuman)


@pytest.mark.parametrize(("spec", "kappa"), [
    ("simulated", 0.0), ("expert", 0.0), ({"kappa": 0.3}, 0.3), ({"kind": "simulated", "kappa": 0.3}, 0.3),
    (HumanParams(kappa=0.3), 0.3), (HumanConfig(kappa=0.3), 0.3),
])
def test_names_parameters_and_configs_give_a_simulated_human_with_those_parameters(task, spec, kappa):
    human = resolve_human(spec, task, seed=1)
    assert isinstance(human, SimulatedHuman) and human.params.kappa == kappa


def test_a_minimal_human_and_a_factory_are_wrapped_with_the_lifecycle_defaults(task):
    for spec in (Minimal(), lambda t: Minimal()):
        human = resolve_human(spec, task)
        assert isinstance(human, HumanBase) and human.act(None, 1, None) == Decision(True, 0)
        human.reset(seed=3)
        assert human.human.seed == 3
    full = NoHuman()
    assert as_human(full) is full  # a complete human is used as it is


@pytest.mark.parametrize(("spec", "error", "match"), [
    ("robot", ValueError, "unknown human 'robot'; use simulated, expert, none, keyboard or gamepad"),
    ({"kind": "robot"}, ValueError, "unknown human kind 'robot'"),
    (42, TypeError, "cannot make a human out of 42"),
])
def test_an_unknown_specification_is_a_named_error(task, spec, error, match):
    with pytest.raises(error, match=match):
        resolve_human(spec, task)


def test_as_human_refuses_an_object_without_reset_and_act():
    with pytest.raises(TypeError, match="is not a human: it needs reset"):
        as_human(object())
