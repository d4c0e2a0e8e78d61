"""``pvp-hitl reproduce``: a run made again from the small files a study commits comes out bit for bit the same;
one whose logs another config made does not, and the first differing line is named; an edited or unsealed run is
refused before any work; a stopped reproduce goes on where it left off."""

import json
import shutil

import pytest

from pvp_hitl import cli
from pvp_hitl.run.trainer import train
from runlog.manifest import FILES, read_summary, seal
from tests.pvp_hitl.fakes import small
from tests.pvp_hitl.run.stop_signals import stop_at

COMMITTED = ("config.toml", "eval.csv", "summary.json")  # what collect.py commits of a run


def committed(run, to):
    to.mkdir()
    for name in COMMITTED:
        shutil.copy(run / name, to / name)
    return to


def test_a_run_made_again_from_its_committed_files_is_the_same_bit_for_bit(run_dir, tmp_path, capsys):
    first = committed(run_dir, tmp_path / "committed")
    assert cli.main(["reproduce", str(first), "--out", str(tmp_path / "again")]) == 0
    out = capsys.readouterr().out
    assert "reproduced bit for bit" in out
    for name in ("steps.csv", "eval.csv", "weights.pt", "best.pt"):
        assert f"  {name:<11} same:" in out
    assert "this CPU: " in out
    assert (tmp_path / "again" / "steps.csv").read_bytes() == (run_dir / "steps.csv").read_bytes()
    assert json.loads((tmp_path / "again" / "summary.json").read_text())["sha256"] == \
        json.loads((run_dir / "summary.json").read_text())["sha256"]


def test_logs_that_another_config_made_are_not_reproduced_and_the_first_differing_line_is_named(run_dir, tmp_path,
                                                                                                 capsys):
    other = tmp_path / "seed1"
    train(small(seed=1), other)
    forged = tmp_path / "forged"  # seed 1's logs and weights, sealed under seed 0's config: a false claim
    shutil.copytree(other, forged)
    shutil.copy(run_dir / "config.toml", forged / "config.toml")
    summary = read_summary(forged / "summary.json")
    weights = {name: summary[FILES][name]["tensors_sha256"] for name in ("weights.pt", "best.pt")}
    (forged / "summary.json").write_text(json.dumps(seal(summary, forged, weights)))
    assert cli.main(["reproduce", str(forged), "--out", str(tmp_path / "again")]) == 1
    out = capsys.readouterr().out
    assert "NOT reproduced" in out
    steps = next(line for line in out.splitlines() if line.startswith("  steps.csv"))
    assert "DIFFERS" in steps and "first differs at line " in steps
    assert f"  {'weights.pt':<11} DIFFERS:" in out


def test_an_edited_run_is_refused_in_one_line_before_any_work(run_dir, tmp_path, capsys):
    first = committed(run_dir, tmp_path / "committed")
    with open(first / "eval.csv", "a") as f:
        f.write("999,test,1.0,0,0,1,nan,nan\n")
    assert cli.main(["reproduce", str(first), "--out", str(tmp_path / "again")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pvp-hitl reproduce: error: ") and "eval.csv" in err and err.count("\n") == 1
    assert not (tmp_path / "again").exists()


@pytest.mark.parametrize("summary", [None, {"task": "minigrid-empty"}], ids=["missing", "unsealed"])
def test_a_run_without_a_sealed_summary_is_refused_naming_it(run_dir, tmp_path, capsys, summary):
    first = committed(run_dir, tmp_path / "committed")
    if summary is None:
        (first / "summary.json").unlink()
    else:
        (first / "summary.json").write_text(json.dumps(summary))
    assert cli.main(["reproduce", str(first), "--out", str(tmp_path / "again")]) == 2
    err = capsys.readouterr().err
    assert f"{first / 'summary.json'}: {'missing' if summary is None else 'not sealed'}" in err


def test_a_stopped_reproduce_goes_on_from_its_checkpoint_and_still_comes_out_the_same(run_dir, tmp_path, capsys):
    first = committed(run_dir, tmp_path / "committed")
    again = tmp_path / "again"
    stopped = train(small(), again, task=stop_at(120))  # as a SIGINT would stop `pvp-hitl reproduce`
    assert stopped["stopped_by"] == "SIGINT" and (again / "checkpoint.pt").exists()
    assert cli.main(["reproduce", str(first), "--out", str(again)]) == 0
    out = capsys.readouterr().out
    assert "reproduced bit for bit" in out and "(resumed there)" in out
    assert (again / "steps.csv").read_bytes() == (run_dir / "steps.csv").read_bytes()


def test_a_directory_that_holds_the_finished_run_is_only_compared(run_dir, tmp_path, capsys, monkeypatch):
    first = committed(run_dir, tmp_path / "committed")
    again = tmp_path / "again"
    shutil.copytree(run_dir, again)

    def no_training(*args, **kwargs):
        raise AssertionError("trained again")

    monkeypatch.setattr("pvp_hitl.run.trainer.train", no_training)
    monkeypatch.setattr("pvp_hitl.run.trainer.resume", no_training)
    assert cli.main(["reproduce", str(first), "--out", str(again)]) == 0
    out = capsys.readouterr().out
    assert "reproduced bit for bit" in out and "(not made again now)" in out


def test_the_run_itself_is_refused_as_the_directory_to_make_it_again_in(run_dir, tmp_path, capsys):
    first = committed(run_dir, tmp_path / "committed")
    assert cli.main(["reproduce", str(first), "--out", str(tmp_path / "committed" / ".." / "committed")]) == 2
    assert "is RUN itself" in capsys.readouterr().err


def test_a_directory_holding_another_configs_run_is_refused(run_dir, tmp_path, capsys):
    first = committed(run_dir, tmp_path / "committed")
    other = tmp_path / "seed2"
    train(small(seed=2, steps=60), other)
    assert cli.main(["reproduce", str(first), "--out", str(other)]) == 2
    assert "holds a finished run of another config" in capsys.readouterr().err


def test_several_runs_are_each_made_again_under_out_and_all_are_checked_before_any_work(run_dir, tmp_path, capsys):
    a, b = committed(run_dir, tmp_path / "a"), committed(run_dir, tmp_path / "b")
    assert cli.main(["reproduce", str(a), str(b), "--out", str(tmp_path / "again")]) == 0
    out = capsys.readouterr().out
    assert "2 of 2 runs reproduced bit for bit" in out
    assert (tmp_path / "again" / "a" / "steps.csv").exists() and (tmp_path / "again" / "b" / "steps.csv").exists()
    (b / "summary.json").unlink()
    assert cli.main(["reproduce", str(a), str(b), "--out", str(tmp_path / "fresh")]) == 2
    assert f"{b / 'summary.json'}: missing" in capsys.readouterr().err
    assert not (tmp_path / "fresh").exists()  # a's run was not started: b was refused first
