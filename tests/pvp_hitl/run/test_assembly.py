"""pvp_hitl.run.assembly: a run's tasks, its human as the variant asks, its replay."""

from __future__ import annotations

import gymnasium as gym
import pytest

from human_models import Decision, HumanBase, NoHuman, SimulatedHuman, WarmStartHuman
from human_models.demonstrator import AlwaysIntervene, SimulatedDemonstrator
from pvp_hitl.config import HumanConfig, LearnerConfig, RunConfig
from pvp_hitl.learners.rounds import round_schedule
from pvp_hitl.learners.variants import resolve_run_config, variant
from pvp_hitl.run import assembly
from pvp_hitl.run.assembly import action_dim, config_task, evaluation_task, run_human, run_sampler, training_task
from pvp_hitl.tasks.minigrid import EmptyRandom6x6


class Watcher(HumanBase):
    """A human of a test's own: never takes over."""

    def reset(self, *, seed=None):
        pass

    def act(self, observation, novice_action, state):
        return Decision(False, novice_action)


def _resolved(algo: str, **fields) -> RunConfig:
    cfg = RunConfig(task="minigrid-empty", algo=algo, steps=600, **fields)
    return resolve_run_config(cfg, variant(algo, True))


@pytest.fixture(scope="module")
def task():
    t = EmptyRandom6x6()
    yield t
    t.close()


def test_the_config_task_has_its_options_and_a_persons_renders_frames(monkeypatch):
    made = []
    monkeypatch.setattr(assembly, "make_task", lambda task_id, **kwargs: made.append((task_id, kwargs)))
    config_task(RunConfig(task="highway", task_options={"vehicles_count": 3}))
    training_task(RunConfig(task="minigrid-empty", human=HumanConfig(kind="keyboard")))
    training_task(RunConfig(task="minigrid-empty"))
    assert made == [("highway", {"render_mode": None, "vehicles_count": 3}),
                    ("minigrid-empty", {"render_mode": "rgb_array"}), ("minigrid-empty", {"render_mode": None})]


def test_a_given_task_is_trained_on_as_is_and_evaluated_on_a_new_instance_of_its_class(task):
    cfg = RunConfig(task="minigrid-tworoom")
    assert training_task(cfg, task) is task
    second = evaluation_task(cfg, task)
    assert type(second) is EmptyRandom6x6 and second is not task
    second.close()


def test_the_rl_baselines_share_control_with_nobody_even_when_given_a_human(task):
    cfg = _resolved("dqn")
    assert isinstance(run_human(cfg, variant("dqn", True), task, Watcher()), NoHuman)


def test_pvp_gets_the_given_human_else_the_configured_one(task):
    cfg = _resolved("pvp", human=HumanConfig(epsilon=0.1))
    given = Watcher()
    assert run_human(cfg, variant("pvp", True), task, given) is given
    built = run_human(cfg, variant("pvp", True), task)
    assert isinstance(built, SimulatedHuman) and built.epsilon == 0.1


def test_bc_demonstrates_at_every_step_a_simulated_human_through_its_action_model(task):
    cfg = _resolved("bc")
    assert isinstance(run_human(cfg, variant("bc", True), task), SimulatedDemonstrator)
    assert isinstance(run_human(cfg, variant("bc", True), task, Watcher()), AlwaysIntervene)


@pytest.mark.parametrize("algo", ["hg-dagger", "iwr"])
def test_the_round_protocols_demonstrate_through_the_warm_start_then_hand_over_to_the_human(task, algo):
    cfg = _resolved(algo, learner=LearnerConfig(rounds=2))
    human = run_human(cfg, variant(algo, True), task)
    assert isinstance(human, WarmStartHuman) and isinstance(human.human, SimulatedHuman)
    assert human.warmup_steps == round_schedule(cfg.learner, cfg.steps)[0] == 200


@pytest.mark.parametrize(("algo", "balanced", "novice"), [("pvp", True, True), ("pvp-no-bb", False, True),
                                                          ("pvp-no-nb", False, False), ("dqn", False, True)])
def test_the_replay_holds_at_most_the_runs_steps_and_is_balanced_as_the_variant_says(task, algo, balanced, novice):
    cfg = _resolved(algo)
    sampler = run_sampler(cfg, variant(algo, True), task)
    assert (sampler.balanced, sampler.use_novice) == (balanced, novice)
    assert sampler.human.capacity == min(cfg.learner.buffer_size, cfg.steps) == 600
    assert (sampler.novice is sampler.human) == (not balanced)


def test_the_action_dimension_of_a_continuous_task_is_its_vector_length_and_of_a_discrete_one_none(task):
    class Continuous:
        discrete = False
        action_space = gym.spaces.Box(-1, 1, shape=(2, 3))

    assert action_dim(task) is None
    assert action_dim(Continuous()) == 6
