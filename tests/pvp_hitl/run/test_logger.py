"""The training loggers (pvp_hitl/run/logger.py) without a backend: loss terms averaged between logs, the config
flattened for hparams, every logger called together, and none made when none is asked for. TensorBoard and W&B
through a run: test_trainer.py."""

from __future__ import annotations

import pytest
import torch

from pvp_hitl.run.logger import Loggers, _Accumulating, flat_config, make_loggers


class _Recording(_Accumulating):
    def __init__(self) -> None:
        super().__init__()
        self.calls: list[tuple] = []

    def scalar(self, name: str, value: float, step: int) -> None:
        self.calls.append(("scalar", name, value, step))

    def hparams(self, config: dict, metrics: dict) -> None:
        self.calls.append(("hparams", config, metrics))

    def close(self) -> None:
        self.calls.append(("close",))


def test_loss_terms_are_the_mean_over_the_updates_since_the_last_flush():
    log = _Recording()
    for td, pv in ((1.0, 4.0), (3.0, 2.0)):
        log.add_terms({"td": torch.tensor(td), "pv": torch.tensor(pv)})
    log.flush_terms(10)
    log.add_terms({"td": torch.tensor(5.0)})
    log.flush_terms(20)
    log.flush_terms(30)  # nothing since: nothing logged
    assert log.calls == [("scalar", "loss/td", 2.0, 10), ("scalar", "loss/pv", 3.0, 10),
                         ("scalar", "loss/td", 5.0, 20)]


def test_accumulating_keeps_no_graph_and_does_not_alias_the_learners_tensor():
    log, term = _Recording(), torch.tensor(1.0, requires_grad=True)
    log.add_terms({"td": term * 2})
    log.add_terms({"td": term * 2})
    assert not log._sums["td"].requires_grad
    first = torch.tensor(1.0)
    other = _Recording()
    other.add_terms({"x": first})
    other.add_terms({"x": torch.tensor(2.0)})
    assert float(first) == 1.0  # summed into a copy


def test_flat_config_joins_table_keys_with_dots_and_writes_lists_as_strings():
    assert flat_config({"algo": "pvp", "steps": 10, "learner": {"lr": 1e-4, "hidden": [64, 64]}, "x": None}) == {
        "algo": "pvp", "steps": 10, "learner.lr": 1e-4, "learner.hidden": "[64, 64]", "x": "None"}


def test_loggers_call_every_logger_in_turn():
    a, b = _Recording(), _Recording()
    both = Loggers([a, b])
    both.add_terms({"td": torch.tensor(2.0)})
    both.flush_terms(1)
    both.scalar("eval/success", 0.5, 2)
    both.hparams({"algo": "pvp"}, {"success": 0.5})
    both.close()
    assert a.calls == b.calls == [("scalar", "loss/td", 2.0, 1), ("scalar", "eval/success", 0.5, 2),
                                  ("hparams", {"algo": "pvp"}, {"success": 0.5}), ("close",)]


def test_no_logger_asked_for_is_none(tmp_path):
    assert make_loggers(tmp_path, {}, tensorboard=False, wandb=False) is None
    assert not list(tmp_path.iterdir())


def test_base_scalar_is_abstract():
    with pytest.raises(NotImplementedError):
        _Accumulating().scalar("x", 1.0, 0)
