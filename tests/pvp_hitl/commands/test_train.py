"""``pvp-hitl train``: its flags and the RunConfig they give (``--set``, ``--human-rate``), resume's refusal of flags
that would change a run, and resource errors as one line with the kept checkpoint said (pvp_hitl.cli.fail)."""

import errno
import os

import numpy as np

from pvp_hitl import cli
from pvp_hitl.commands import train as train_command
from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import Trainer

#: one gradient step per environment step, not MiniGrid PVP's 32: these tests pin where a run's error lands, not
#: what it learns
TRAIN = ["--task", "minigrid-empty", "--steps", "300", "--no-progress", "--eval-every", "0",
         "--set", "run.checkpoint_every=100", "--set", "learner.learning_starts=20", "--set", "learner.batch_size=32",
         "--set", "learner.buffer_size=300", "--set", "learner.gradient_steps=1"]


def test_out_of_memory_in_train_is_one_line_and_says_the_checkpoint_is_kept(tmp_path, capsys, monkeypatch):
    learn = Trainer.learn

    def short_of_memory(self):
        if self.counters["step"] >= 150:
            raise MemoryError
        learn(self)

    monkeypatch.setattr(Trainer, "learn", short_of_memory)
    run = tmp_path / "run"
    assert cli.main(["train", *TRAIN, "--out", str(run)]) == 2
    assert capsys.readouterr().err == (f"pvp-hitl train: error: out of memory; the last checkpoint is kept: "
                                       f"pvp-hitl train --resume {run}\n")
    assert (run / "checkpoint.pt").exists()


def test_a_full_disk_in_train_names_the_file_and_the_kept_checkpoint(tmp_path, capsys, monkeypatch):
    run = tmp_path / "run"
    fsync = os.fsync

    def full_at_the_second_checkpoint(fd):
        if ".checkpoint.pt.new" in os.readlink(f"/proc/self/fd/{fd}") and (run / "checkpoint.pt").exists():
            raise OSError(errno.ENOSPC, "No space left on device")
        fsync(fd)

    monkeypatch.setattr(os, "fsync", full_at_the_second_checkpoint)
    assert cli.main(["train", *TRAIN, "--out", str(run)]) == 2
    assert capsys.readouterr().err == (f"pvp-hitl train: error: ENOSPC: No space left on device "
                                       f"({run / '.checkpoint.pt.new'}); the last checkpoint is kept: "
                                       f"pvp-hitl train --resume {run}\n")


def test_human_rate_reaches_the_config_and_the_persons_device(monkeypatch):
    from pvp_hitl.envs import humans

    args = train_command.parser().parse_args(["--human", "keyboard", "--human-rate", "8", "--out", "x"])
    cfg = train_command.config_from_args(args)
    assert (cfg.human.kind, cfg.human.rate) == ("keyboard", 8.0)
    seen = []
    monkeypatch.setattr(humans, "resolve_human", lambda spec, task: seen.append(spec))
    humans.human_from_config(cfg.human, None, 0)
    humans.human_from_config(RunConfig.from_dict({"human": {"kind": "keyboard"}}).human, None, 0)
    assert seen == [{"kind": "keyboard", "fps": 8.0}, "keyboard"]  # none given: the device's default
    assert "rate" not in RunConfig().to_dict()["human"]  # a simulated run's config.toml is unchanged


def test_resume_refuses_flags_that_would_change_the_run(run_dir, capsys):
    assert cli.main(["train", "--resume", str(run_dir), "--algo", "dqn", "--epsilon", "0.2"]) == 2
    err = capsys.readouterr().err
    assert "--algo, --epsilon would change it" in err


def test_set_reaches_any_config_key_and_version_and_help_are_there(tmp_path, capsys):
    from pvp_hitl.commands.train import config_from_args
    from pvp_hitl.commands.train import parser as _train_parser

    args = _train_parser().parse_args(["--set", "learner.lr=3e-4", "--set", "human.delay=2", "--set",
                                       "learner.hidden=[64, 64]", "--set", "task=minigrid-fourroom"])
    cfg = config_from_args(args)
    assert (cfg.learner.lr, cfg.human.delay, cfg.learner.hidden, cfg.task) == (3e-4, 2, [64, 64], "minigrid-fourroom")
    assert cli.main(["--version"]) == 0 and capsys.readouterr().out.startswith("pvp-hitl ")
    help_text = _train_parser().format_help()
    for flag in ("--task", "--algo", "--steps", "--epsilon", "--kappa", "--delay", "--set", "--resume"):
        assert flag in help_text
    assert "default 10000" in help_text.replace("\n", " ").replace("  ", " ")
    assert np.isfinite(cfg.learner.lr)
