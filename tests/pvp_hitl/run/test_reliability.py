"""Faults and bad input around a run: short or edited logs, two writers, bad configs, corrupt
checkpoints, someone else's directory, environment failures (issue: reliability)."""

import errno
import os

import pandas as pd
import pytest
import torch

from analysis.runs import load_run
from pvp_hitl.cli import main as cli_main
from pvp_hitl.config import RunConfig
from pvp_hitl.run.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from pvp_hitl.run.rundir import RunDirError, RunLock
from pvp_hitl.run.trainer import resume, train
from pvp_hitl.validation import validate_config
from runlog.atomic import write_bytes
from runlog.steplog import StepLogError


def small(steps=300, **overrides) -> RunConfig:
    data = {"task": "minigrid-empty", "algo": "pvp", "steps": steps, "seed": 0,
            "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1, "buffer_size": 5000},
            "eval": {"every": 0, "episodes": 2}, "run": {"checkpoint_every": 100, "progress": False}}
    data.update(overrides)
    return RunConfig.from_dict(data)


def _killed_run(tmp_path, steps=300):
    """A finished run made to look killed after its last checkpoint (summary and weights removed)."""
    run = tmp_path / "run"
    train(small(steps), run)
    (run / "summary.json").unlink()
    return run, load_checkpoint(run / "checkpoint.pt")


# -- 1. step logs that went short ----------------------------------------------------------------
def test_resuming_over_a_cut_step_log_is_refused(tmp_path):
    run, ckpt = _killed_run(tmp_path)
    lines = (run / "steps.csv").read_text().splitlines(keepends=True)
    (run / "steps.csv").write_text("".join(lines[:51]))  # 50 rows, the checkpoint is later
    with pytest.raises(StepLogError, match=r"holds 50 rows but the checkpoint holds \d+ steps: the step log was cut"):
        resume(run)


def test_resuming_over_an_edited_step_log_is_refused(tmp_path):
    run, _ = _killed_run(tmp_path)
    lines = (run / "steps.csv").read_text().splitlines(keepends=True)
    lines[10] = lines[10].replace(",0,", ",1,", 1)
    (run / "steps.csv").write_text("".join(lines))
    with pytest.raises(StepLogError, match="the log was edited"):
        resume(run)


def test_resuming_without_the_step_log_is_refused(tmp_path):
    run, _ = _killed_run(tmp_path)
    (run / "steps.csv").unlink()
    with pytest.raises(StepLogError, match="missing but the checkpoint holds"):
        resume(run)


def test_deleting_the_step_log_during_a_run_stops_it(tmp_path):
    from pvp_hitl.tasks.minigrid import EmptyRandom6x6

    run = tmp_path / "run"

    class DeletesTheLog(EmptyRandom6x6):
        steps = 0

        def _step(self, action):
            DeletesTheLog.steps += 1
            if DeletesTheLog.steps == 150:
                (run / "steps.csv").unlink()
            return super()._step(action)

    with pytest.raises(StepLogError, match="was deleted or replaced while the run wrote it"):
        train(small(), run, task=DeletesTheLog())
    assert not (run / "summary.json").exists()


def test_analysis_refuses_a_log_with_gaps_unless_told(tmp_path):
    run = tmp_path / "run"
    train(small(), run)
    steps = pd.read_csv(run / "steps.csv")
    first_episode = steps[steps.episode == 0]
    steps.drop(first_episode.index).to_csv(run / "steps.csv", index=False)  # starts at a later step
    with pytest.raises(ValueError, match=r"steps.csv holds \d+ rows but summary.json records 300"):
        load_run(run)  # the seal of summary.json first; past it (allow_edited), the log's own checks
    with pytest.raises(ValueError, match="column step must run 0, 1, ..."):
        load_run(run, allow_edited=True)
    assert len(load_run(run, allow_gaps=True, allow_edited=True).steps) == len(steps) - len(first_episode)
    steps.iloc[:100].to_csv(run / "steps.csv", index=False)  # cut short of summary.json's total_steps
    with pytest.raises(ValueError, match="holds 100 rows but the run took 300 steps"):
        load_run(run, allow_edited=True)


# -- 2. one writer per run -----------------------------------------------------------------------
def test_a_second_writer_of_a_run_is_refused(tmp_path):
    run, _ = _killed_run(tmp_path)
    with RunLock(run), pytest.raises(RunDirError, match=r"another process \(pid \d+\) is writing the run"):
        resume(run)
    assert resume(run)["total_steps"] == 300  # the lock is released with its holder


# -- 3. configs checked before anything runs -------------------------------------------------------
@pytest.mark.parametrize("override, message", [
    ({"learner": {"gamma": 2.0}}, "learner.gamma must be in (0, 1), got 2.0"),
    ({"learner": {"gradient_steps": -3}}, "learner.gradient_steps must be >= 1, got -3"),
    ({"learner": {"batch_size": 0}}, "learner.batch_size must be >= 1, got 0"),
    ({"eval": {"every": -5}}, "eval.every must be >= 0"),
    ({"learner": {"hidden": ["a"]}}, "learner.hidden must be list[int], got ['a']"),
    ({"learner": {"lr": "fast"}}, "learner.lr must be float or None, got 'fast'"),
    ({"seed": 1e23}, "seed must be int, got 1e+23"),
    ({"algo": "td3"}, "algo: algo 'td3' is TD3-based and needs a continuous action space"),
    ({"human": {"epsilon": 1.5}}, "human.epsilon must be a probability in [0, 1], got 1.5"),
    ({"human": {"kind": "telepathy"}}, "human.kind must be one of simulated, keyboard, gamepad"),
    ({"human": {"profile": "wheel"}}, "human.profile: profile 'wheel' applies to continuous actions"),
])
def test_a_bad_config_value_is_named_before_anything_is_written(tmp_path, override, message):
    data = small().to_dict()
    for key, value in override.items():
        data[key] = {**data[key], **value} if isinstance(value, dict) else value
    with pytest.raises(ValueError) as err:
        cfg = RunConfig.from_dict(data)
        validate_config(cfg)
        train(cfg, tmp_path / "run")
    assert message in str(err.value)
    assert not (tmp_path / "run").exists()


def test_a_table_given_a_number_is_a_clear_error():
    with pytest.raises(ValueError, match="config key human must be a table of HumanConfig keys, got 5"):
        RunConfig.from_dict({"human": 5})


def test_the_cli_reports_config_errors_on_stderr_with_status_2(tmp_path, capsys):
    code = cli_main(["train", "--task", "minigrid-empty", "--epsilon", "1.5", "--out", str(tmp_path / "run")])
    err = capsys.readouterr()
    assert code == 2 and "human.epsilon must be a probability" in err.err and err.out == ""
    assert not (tmp_path / "run").exists()


# -- 5. checkpoint integrity -----------------------------------------------------------------------
def test_a_corrupt_latest_checkpoint_falls_back_to_the_previous_one_and_ends_identically(tmp_path, capsys):
    reference = tmp_path / "reference"
    train(small(), reference)
    run, _ = _killed_run(tmp_path)
    data = bytearray((run / "checkpoint.pt").read_bytes())
    for i in range(300, 320):
        data[-i] ^= 0xFF
    (run / "checkpoint.pt").write_bytes(bytes(data))
    resume(run)
    assert "resuming from the previous checkpoint" in capsys.readouterr().err
    a, b = (torch.load(d / "weights.pt", weights_only=True) for d in (reference, run))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert pd.read_csv(run / "steps.csv").equals(pd.read_csv(reference / "steps.csv"))


def test_a_checkpoint_that_is_not_a_run_state_is_refused(tmp_path):
    run, _ = _killed_run(tmp_path)
    save_checkpoint(run / "checkpoint.pt", [1, 2, 3])  # type: ignore[arg-type]
    (run / "checkpoint.prev.pt").unlink()
    with pytest.raises(CheckpointError, match="is not a run state"):
        resume(run)


# -- 6. someone else's directory -------------------------------------------------------------------
def test_a_non_empty_directory_that_is_not_a_run_is_refused_and_left_alone(tmp_path):
    foreign = tmp_path / "theirs"
    foreign.mkdir()
    (foreign / "config.toml").write_text("mine = true\n")
    (foreign / "summary.json").write_text("{}")
    with pytest.raises(RunDirError, match="is not empty and holds no run of pvp-hitl's"):
        train(small(), foreign)
    assert (foreign / "config.toml").read_text() == "mine = true\n" and sorted(os.listdir(foreign)) == [
        "config.toml", "summary.json"]


def test_out_that_is_a_file_is_a_clear_error(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("x")
    assert cli_main(["train", "--task", "minigrid-empty", "--steps", "50", "--out", str(target)]) == 2
    assert "is a file, not a directory" in capsys.readouterr().err


# -- 7. environment failures -----------------------------------------------------------------------
def test_a_full_disk_leaves_no_temporary_file_and_the_old_content(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text("old")

    class Full:
        def __call__(self, f):
            f.write(b"partial")
            raise OSError(errno.ENOSPC, "No space left on device", str(path))

    from runlog.atomic import replace_atomically

    with pytest.raises(OSError, match="No space left"):
        replace_atomically(path, Full())
    assert path.read_text() == "old" and sorted(os.listdir(tmp_path)) == ["summary.json"]
    write_bytes(path, b"new")
    assert path.read_text() == "new"


# -- 8. smaller --------------------------------------------------------------------------------------
def test_a_resumed_runs_summary_counts_the_time_of_every_segment(tmp_path):
    run, ckpt = _killed_run(tmp_path)
    import json

    before = json.loads(ckpt["counters"])["wall_time"]
    assert before > 0
    summary = resume(run)
    assert summary["wall_time"] > before


def test_a_checkpoint_of_an_earlier_version_resumes_when_only_new_fields_differ(tmp_path):
    import json

    reference = tmp_path / "reference"
    train(small(), reference)
    run, _ = _killed_run(tmp_path)
    for path in (run / "checkpoint.pt", run / "checkpoint.prev.pt"):  # as an older version wrote them
        state = load_checkpoint(path)
        old = json.loads(state["config"])
        del old["run"]["log_every"], old["learner"]["td_loss"]  # fields added later, at their defaults now
        save_checkpoint(path, {**state, "config": json.dumps(old)})
    (run / "checkpoint.prev.pt").unlink()
    resume(run)
    a, b = (torch.load(d / "weights.pt", weights_only=True) for d in (reference, run))
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_checkpoint_whose_config_differs_names_the_keys(tmp_path):
    import json

    run, _ = _killed_run(tmp_path)
    state = load_checkpoint(run / "checkpoint.pt")
    other = json.loads(state["config"])
    other["learner"]["lr"] = 0.5
    save_checkpoint(run / "checkpoint.pt", {**state, "config": json.dumps(other)})
    with pytest.raises(ValueError, match=r"different configuration \(differs in learner.lr\)"):
        resume(run)
