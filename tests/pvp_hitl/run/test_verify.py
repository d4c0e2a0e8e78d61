"""pvp_hitl/run/verify.py: a finished run's weights are checked against the digest its sealed summary records,
a killed run's checkpoint says what it had written, and warnings are one line each."""

import pytest
import torch

from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import train
from pvp_hitl.run.verify import checkpoint_record, verified_weights, verify_run, warn
from pvp_hitl.run.weights import load_weights_file, save_weights
from runlog.manifest import EditedRunError, read_summary


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("verify") / "run"
    train(RunConfig.from_dict({"task": "minigrid-empty", "algo": "pvp", "steps": 60, "seed": 0,
                               "learner": {"learning_starts": 20, "batch_size": 16},
                               "eval": {"every": 0, "episodes": 1}, "run": {"progress": False}}), out)
    return out


def test_the_weights_a_run_wrote_load_without_a_warning(run):
    weights, warnings = verified_weights(run, "weights.pt", read_summary(run / "summary.json"))
    assert warnings == [] and weights.keys() == load_weights_file(run / "weights.pt")[0].keys()


def test_weights_other_than_those_the_summary_records_are_refused_unless_allowed(run, tmp_path):
    edited = tmp_path / "run"
    edited.mkdir()
    for name in ("summary.json", "weights.pt"):
        (edited / name).write_bytes((run / name).read_bytes())
    weights = load_weights_file(run / "weights.pt")[0]
    first = next(iter(weights))
    save_weights(edited / "weights.pt", {**weights, first: weights[first] + 1.0})  # a valid file of other tensors
    summary = read_summary(edited / "summary.json")
    with pytest.raises(EditedRunError, match="weights.pt is not the file the run wrote.*--allow-edited goes on"):
        verified_weights(edited, "weights.pt", summary)
    got, warnings = verified_weights(edited, "weights.pt", summary, allow_edited=True)
    assert torch.equal(got[first], weights[first] + 1.0) and "going on: --allow-edited" in warnings[0]


def test_weights_without_a_summary_or_digest_are_said_to_be_unverified(run, tmp_path):
    path = tmp_path / "weights.pt"
    torch.save(load_weights_file(run / "weights.pt")[0], path)  # an earlier version's file: no digest
    assert "carries no digest" in verified_weights(tmp_path, "weights.pt", None)[1][0]


def test_a_checkpoint_records_the_config_and_the_step_logs_rows_and_a_bad_one_records_nothing(run, tmp_path):
    record = checkpoint_record(run)
    assert record["config"]["task"] == "minigrid-empty" and record["steps.csv"]["rows"] == 60
    assert checkpoint_record(tmp_path) is None
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    assert checkpoint_record(tmp_path) is None


def test_verify_run_checks_against_the_sealed_summary_else_against_the_checkpoint(run, tmp_path):
    summary, verification = verify_run(run, names=("steps.csv",))
    assert summary["total_steps"] == 60 and (verification.source, verification.warnings) == ("summary.json", [])
    killed = tmp_path / "killed"  # as a run killed after its checkpoint: no summary.json
    killed.mkdir()
    for name in ("steps.csv", "checkpoint.pt", "config.toml"):
        (killed / name).write_bytes((run / name).read_bytes())
    summary, verification = verify_run(killed, names=("steps.csv",))
    assert summary is None and verification.source == str(killed / "checkpoint.pt")


def test_each_warning_is_one_line_on_stderr_named_by_the_program(capsys):
    warn("pvp-hitl eval", ["first", "second"])
    assert capsys.readouterr().err == "pvp-hitl eval: warning: first\npvp-hitl eval: warning: second\n"
