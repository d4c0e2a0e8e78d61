"""The command line's one error convention (pvp_hitl.cli.fail): one line on stderr naming what and where, exit
2, for resource errors too (a full disk, out of memory, an import that fails), with the kept checkpoint said."""

import shutil

import pytest

from pvp_hitl import cli
from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import train


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    run = tmp_path_factory.mktemp("cli") / "run"
    train(RunConfig.from_dict({
        "task": "minigrid-empty", "algo": "pvp", "steps": 300, "seed": 0, "human": {"kappa": 0.1},
        "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1, "buffer_size": 5000},
        "eval": {"every": 0, "episodes": 2}, "run": {"checkpoint_every": 100, "progress": False}}), run)
    return run


@pytest.mark.parametrize("error, line", [
    (RuntimeError("[enforce fail at alloc_cpu.cpp:127] err == 0. DefaultCPUAllocator: can't allocate memory: you "
                  "tried to allocate 147456 bytes. Error code 12 (Cannot allocate memory)\nmore"),
     "out of memory ([enforce fail at alloc_cpu.cpp:127] err == 0. DefaultCPUAllocator: can't allocate memory: you "
     "tried to allocate 147456 bytes. Error code 12 (Cannot allocate memory))"),
    (RuntimeError("std::bad_alloc"), "out of memory (std::bad_alloc)"),
    (MemoryError(), "out of memory"),
    (ImportError("libtorch_cpu.so: failed to map segment from shared object", name="torch._C"),
     "cannot import torch._C (libtorch_cpu.so: failed to map segment from shared object) (too little memory to "
     "load it?)"),
])
def test_what_escapes_a_command_for_lack_of_memory_is_one_line_exit_2(capsys, monkeypatch, error, line):
    def fails(argv):
        raise error

    monkeypatch.setitem(cli.COMMANDS, "report", (fails, "aggregate"))
    assert cli.main(["report", "somewhere"]) == 2
    assert capsys.readouterr().err == f"pvp-hitl report: error: {line}\n"
    error = RuntimeError("a bug")  # what is not a resource error is not hidden as a line
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["report", "somewhere"])


def test_bound_of_a_killed_run_is_checked_against_its_checkpoint(finished, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    (run / "summary.json").unlink()
    assert cli.main(["bound", str(run), "--no-write"]) == 0
    assert capsys.readouterr().err == ""  # the final checkpoint holds every row: all verified
    lines = (run / "steps.csv").read_text().splitlines(keepends=True)
    (run / "steps.csv").write_text("".join(lines[:101]))
    assert cli.main(["bound", str(run), "--no-write"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"holds 100 rows but {run / 'checkpoint.pt'} holds 300 steps: the log was cut" in err


# -- the human's flags: generated from HumanParams' declaration, as they were on 712bb34 ----------------------
HELP_712BB34 = {  # pvp_hitl/cli.py's hand-written help of 712bb34, which the declaration generates now
    "delay": "reaction delay in steps (default 0)",
    "epsilon": "error rate ε in [0, 1] (default 0)",
    "kappa": "miss rate κ in [0, 1] (default 0)",
    "release_after": "acceptable novice steps before the human releases (default 1)",
    "profile": "device profile (continuous tasks)",
    "action_noise": "the human's action noise (continuous tasks): gaussian = expert + N(0, σ²), teacher = a draw "
                    "from the expert's Gaussian (default none)",
    "action_sigma": "σ of gaussian noise; a deterministic expert's declared std for teacher noise and the density "
                    "rule (default 0)",
    "lapse_length": "mean lapse length L >= 1 in steps; 1 = i.i.d. misses (default 1)",
    "kappa_end": "fatigue: κ at the run's last step (default: κ throughout)",
    "epsilon_end": "fatigue: ε at the run's last step (default: ε throughout)",
    "delay_end": "fatigue: the delay at the run's last step (default: the delay)",
    "no_brake": "the human never brakes: throttle max(0, ·) (continuous tasks with a throttle axis)",
    "takeover_rule": "oracle: take over on violations; density: when the expert's density at the novice's action is "
                     "below --density-threshold (default oracle)",
    "density_threshold": "the density rule's threshold (default 0.05)",
}


def test_the_human_flags_keep_712bb34s_names_and_help():
    from human_models.params import PARAMS

    assert {p.name: p.help_text for p in PARAMS} == HELP_712BB34
    assert [p.flag for p in PARAMS] == ["--" + name.replace("_", "-") for name in HELP_712BB34]


def test_a_bare_call_is_a_usage_error_on_stderr_and_help_is_usage_on_stdout(capsys):
    assert cli.main([]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("usage: pvp-hitl") and "train" in err
    assert cli.main(["--help"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.startswith("usage: pvp-hitl")


@pytest.mark.parametrize(("argv", "says"), [
    (["rollout", "--task", "nope"], "unknown task 'nope'"),
    (["rollout", "--epsilon", "2"], "epsilon must be a probability in [0, 1], got 2.0"),
    (["bound", "no_such_run"], "no_such_run"),
    ([], "usage: pvp-hitl"),
    (["eval", "no_such_run", "--video", "nodir/x.mp4"], "no_such_run holds no run"),
    (["train", "--steps", "-5", "--out", "never_made"], "steps"),
])
def test_each_bad_command_is_one_line_on_stderr_and_exit_2(argv, says, tmp_path, monkeypatch, capsys):
    """Issue 34, point 5: every subcommand's bad input is one line on stderr (a bare call: its usage) and exit 2."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    out, err = capsys.readouterr()
    assert says in err and out == ""
    assert len(err.splitlines()) == 1 or argv == []
    assert not (tmp_path / "never_made").exists()


def test_the_top_level_parser_is_argparse_s_usage_errors_on_stderr_help_and_version_on_stdout(capsys):
    """Issue 34, point 8: argparse subparsers dispatch; an unknown command is its usage error (stderr, exit 2)."""
    assert cli.main(["nope"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("usage: pvp-hitl") and "invalid choice: 'nope'" in err
    assert cli.main(["--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps the help lines
    assert all(name in out and help_text in out for name, (_, help_text) in cli.COMMANDS.items())
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("pvp-hitl ")


def test_a_command_gets_the_rest_of_the_line_verbatim(monkeypatch):
    seen = []
    monkeypatch.setitem(cli.COMMANDS, "report", (lambda argv: seen.append(argv) or 0, "aggregate"))
    assert cli.main(["report", "-h", "--plot", "DIR", "--version"]) == 0
    assert seen == [["-h", "--plot", "DIR", "--version"]]


