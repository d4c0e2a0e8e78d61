"""load_policy and ``pvp-hitl eval`` verify what they load: the weights' own digest and finiteness, and
config.toml and the weights against the run's sealed summary (or a killed run's checkpoint)."""

import json
import shutil

import pytest
import torch

from pvp_hitl.cli import main as cli_main
from pvp_hitl.run.policy import load_policy
from tests.pvp_hitl.run.fakes import tiny_run


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    return tiny_run(tmp_path_factory.mktemp("policy") / "run", steps=300, batch_size=32, buffer_size=5000, every=100,
                    episodes=2, checkpoint_every=100)


@pytest.fixture
def run(finished, tmp_path):
    shutil.copytree(finished, tmp_path / "run")
    return tmp_path / "run"


def _flip(path, n=42):
    data = bytearray(path.read_bytes())
    start = data.index(b"archive/data/0") + 100
    for i in range(n):
        data[start + 13 * i] ^= 0x40
    path.write_bytes(bytes(data))


def _eval(run, capsys, *args):
    status = cli_main(["eval", str(run), "--episodes", "1", *args])
    return status, capsys.readouterr()


def test_eval_of_weights_with_flipped_bytes_is_one_line_exit_2(run, capsys):
    _flip(run / "weights.pt")
    status, out = _eval(run, capsys)
    assert status == 2 and out.out == ""
    assert out.err.strip().splitlines() == [f"pvp-hitl eval: error: {run / 'weights.pt'} is corrupt: its tensors do "
                                            "not match the SHA-256 they were written with"]


def test_eval_of_best_pt_with_flipped_bytes_is_refused(run, capsys):
    _flip(run / "best.pt")
    status, out = _eval(run, capsys, "--which", "best")
    assert status == 2 and "best.pt is corrupt" in out.err


def test_eval_of_all_nan_weights_is_refused(run, capsys):
    w = torch.load(run / "weights.pt", weights_only=True)
    torch.save({k: torch.full_like(v, float("nan")) for k, v in w.items()}, run / "weights.pt")
    status, out = _eval(run, capsys)
    assert status == 2 and "NaN or infinite values" in out.err and len(out.err.splitlines()) == 1


def test_eval_of_weights_holding_an_int_is_one_line_exit_2(run, capsys):
    torch.save(7, run / "weights.pt")
    status, out = _eval(run, capsys)
    assert status == 2 and out.err.strip() == (f"pvp-hitl eval: error: {run / 'weights.pt'} holds int that is not a "
                                               "dict of named tensors (not a policy's weights)")


def test_weights_of_another_run_are_refused_against_the_summary(run, capsys):
    w = torch.load(run / "weights.pt", weights_only=True)
    from pvp_hitl.run.weights import save_weights

    save_weights(run / "weights.pt", {k: v + 1 for k, v in w.items()})  # a valid file, but not this run's
    with pytest.raises(ValueError, match=r"weights.pt is not the file the run wrote"):
        load_policy(run)


def test_eval_refuses_a_changed_task_unless_allowed(run, capsys):
    cfg = run / "config.toml"
    cfg.write_text(cfg.read_text().replace('task = "minigrid-empty"', 'task = "minigrid-fourroom"'))
    status, out = _eval(run, capsys)
    assert status == 2 and f"{cfg} differs from what the run wrote" in out.err and len(out.err.splitlines()) == 1
    status, out = _eval(run, capsys, "--allow-edited")
    assert status == 0 and "warning:" in out.err and "--allow-edited" in out.err
    assert json.loads(out.out)["episodes"] == 1


def test_a_killed_runs_config_is_checked_against_its_checkpoint(run):
    (run / "summary.json").unlink()
    assert load_policy(run, "best").warnings == []  # checked against checkpoint.pt: nothing to warn
    cfg = run / "config.toml"
    cfg.write_text(cfg.read_text().replace("kappa = 0.0", "kappa = 0.9"))
    with pytest.raises(ValueError, match=r"config.toml differs from the configuration recorded in .*checkpoint.pt "
                                             r"\(human.kappa: 0.9 in the file, 0.0 in"):
        load_policy(run, "best")
