"""``pvp-hitl eval``: a person who stops early keeps the episodes they finished."""

import json

import pytest

from human_models import Decision, HumanBase, StopRequested
from pvp_hitl import cli
from pvp_hitl.run import eval_cli
from tests.pvp_hitl.run.fakes import tiny_run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return tiny_run(tmp_path_factory.mktemp("eval") / "run", steps=100, batch_size=16, buffer_size=100, every=0,
                    episodes=1)


class PersonWhoStops(HumanBase):
    """Takes over with the expert's action (episodes end fast), presses Esc at the start of episode ``stop_in``."""

    def __init__(self, task, stop_in, how="human"):
        self.task, self.stop_in, self.how, self.episodes = task, stop_in, how, 0

    def reset(self, *, seed=None):
        self.episodes += 1

    def act(self, observation, novice_action, state):
        if self.episodes == self.stop_in:
            raise StopRequested("Esc", stopped_by=self.how)
        return Decision(True, self.task.expert(state))


@pytest.mark.parametrize("how, rc", [("human", 0), ("display_lost", 1)])
def test_a_stop_in_eval_keeps_and_prints_the_episodes_done(run_dir, monkeypatch, capsys, how, rc):
    monkeypatch.setattr(eval_cli, "resolve_human", lambda human, task, seed: PersonWhoStops(task, 3, how))
    assert cli.main(["eval", str(run_dir), "--episodes", "5", "--human", "keyboard"]) == rc
    out, err = capsys.readouterr()
    result = json.loads(out)
    assert (result["episodes"], result["stopped_by"], result["success_rate"]) == (2, how, 1.0)
    assert err.strip().splitlines() == [err.strip()] and "stopped after 2 of 5 episodes" in err


def test_a_stop_before_any_episode_ends_gives_no_metrics(run_dir, monkeypatch):
    monkeypatch.setattr(eval_cli, "resolve_human", lambda human, task, seed: PersonWhoStops(task, 1))
    result = eval_cli.evaluate_run(run_dir, episodes=3, human="keyboard")
    assert result["episodes"] == 0 and result["success_rate"] is None and result["stopped_by"] == "human"
