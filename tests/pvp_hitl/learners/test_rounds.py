"""Fix 4 of issue 15: HG-DAgger and IWR run their round protocol by default — a BC warm start on
demonstrations, then rounds of human-gated collection, each followed by retraining on the aggregate,
no update within a round; the online variants stay as flags."""

import pandas as pd
import pytest

from pvp_hitl.config import LearnerConfig, RunConfig
from pvp_hitl.learners.rounds import retrain_steps, round_ends, round_schedule
from pvp_hitl.learners.variants import variant
from pvp_hitl.run.trainer import Trainer


def test_default_schedule_is_the_papers_five_rounds_after_a_warm_start():
    cfg = LearnerConfig(batch_size=100)
    assert round_schedule(cfg, 30_000) == (5000, 5000)
    assert sorted(round_ends(cfg, 30_000)) == [5000, 10_000, 15_000, 20_000, 25_000, 30_000]
    assert retrain_steps(LearnerConfig(batch_size=100), 5000) == 1000  # 20 epochs


def test_round_lengths_are_configurable():
    cfg = LearnerConfig(rounds=2, round_steps=30, warmup_steps=40)
    assert sorted(round_ends(cfg, 120)) == [40, 70, 100, 120]
    with pytest.raises(ValueError, match="round_steps must be a positive integer"):
        round_schedule(LearnerConfig(round_steps=0), 100)


@pytest.mark.parametrize("algo", ["hg-dagger", "iwr"])
def test_round_protocol_is_the_default_and_the_online_variant_a_flag(algo):
    assert variant(algo, discrete=True).rounds
    assert not variant(f"{algo}-online", discrete=True).rounds


class _Counting:
    """Wraps a learner's update to record after which environment step each gradient step came."""

    def __init__(self, trainer):
        self.trainer, self.at = trainer, []
        update = trainer.learner.update

        def counted(batch):
            self.at.append(trainer.counters["step"])
            return update(batch)
        trainer.learner.update = counted


@pytest.mark.parametrize("algo", ["hg-dagger", "iwr"])
def test_warm_start_demonstrates_then_rounds_retrain_only_at_round_ends(tmp_path, algo):
    cfg = RunConfig.from_dict({"task": "minigrid-empty", "algo": algo, "steps": 100, "seed": 0,
                               "human": {"epsilon": 0.0, "kappa": 0.0},
                               "learner": {"batch_size": 16, "rounds": 2, "round_steps": 30, "warmup_steps": 40,
                                           "round_epochs": 1},
                               "eval": {"every": 0, "episodes": 1}, "run": {"progress": False}})
    trainer = Trainer(cfg, tmp_path / "run")
    count = _Counting(trainer)
    trainer.run()
    steps = pd.read_csv(tmp_path / "run" / "steps.csv")
    assert steps.intervene.iloc[:40].all()  # the warm start: the human in control at every step
    assert sorted(set(count.at)) == [40, 70, 100]  # no update within a round
    n_human_at_40 = 40
    assert count.at.count(40) == -(-n_human_at_40 // 16)  # ⌈1 epoch · |D| / batch⌉ on the aggregate
