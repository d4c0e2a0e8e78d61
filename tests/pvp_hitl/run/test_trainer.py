"""The training loop: reward-freeness, determinism, resume after SIGKILL, stop signals, run files, bad input."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import torch

from human_models import Decision, HumanBase, StopRequested
from pvp_hitl.cli import main as cli_main
from pvp_hitl.config import RunConfig
from pvp_hitl.run.checkpoint import load_checkpoint
from pvp_hitl.run.trainer import TIMING_KEYS, NonFiniteLoss, resume, train
from pvp_hitl.tasks.minigrid import EmptyRandom6x6
from tests.pvp_hitl.run.fakes import noisy_reward
from tests.pvp_hitl.run.stop_signals import default_sigint, lines, stop_at, wait_until


def small(algo="pvp", task="minigrid-empty", steps=300, **overrides) -> RunConfig:
    data = {
        "task": task, "algo": algo, "steps": steps, "seed": 0,
        "human": {"epsilon": 0.0, "kappa": 0.0},
        "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 2, "buffer_size": 5000},
        "eval": {"every": 150, "episodes": 3},
        "run": {"checkpoint_every": 100, "progress": False},
    }
    for key, value in overrides.items():
        data[key] = {**data.get(key, {}), **value} if isinstance(value, dict) else value
    return RunConfig.from_dict(data)


def _weights(run_dir):
    return torch.load(run_dir / "weights.pt", weights_only=True)


def _same_weights(a, b):
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("algo, reward_free", [("pvp", True), ("dqn", False)])
def test_replacing_the_task_reward_by_noise_changes_only_reward_using_learners(tmp_path, algo, reward_free):
    train(small(algo), tmp_path / "plain")
    train(small(algo), tmp_path / "noisy", task=noisy_reward(EmptyRandom6x6)())
    assert _same_weights(_weights(tmp_path / "plain"), _weights(tmp_path / "noisy")) == reward_free


def test_same_seed_gives_identical_summary_and_weights(tmp_path):
    a = train(small(), tmp_path / "a")
    b = train(small(), tmp_path / "b")
    drop = lambda s: {k: v for k, v in s.items() if k not in TIMING_KEYS}  # noqa: E731
    assert drop(a) == drop(b)
    assert _same_weights(_weights(tmp_path / "a"), _weights(tmp_path / "b"))
    c = train(small(seed=1), tmp_path / "c")
    assert not _same_weights(_weights(tmp_path / "a"), _weights(tmp_path / "c"))
    assert drop(c) != drop(a)


def test_run_directory_holds_config_steps_eval_and_summary(tmp_path):
    summary = train(small(steps=320), tmp_path / "run")
    run = tmp_path / "run"
    cfg = RunConfig.load(run / "config.toml")
    assert cfg.learner.gamma == 0.99 and cfg.learner.stop_td_at_takeover_start is False  # resolved
    steps = pd.read_csv(run / "steps.csv")
    assert list(steps.step) == list(range(320))
    for col in ("episode", "t", "intervene", "takeover_start", "violation_novice", "violation_human",
                "violation_behavior", "reward", "cost", "terminated", "truncated", "action_novice"):
        assert col in steps.columns
    evals = pd.read_csv(run / "eval.csv")
    assert list(evals.step) == [150, 150, 300, 300, 320, 320]
    assert list(evals.split) == ["val", "test"] * 3
    for key in ("total_steps", "human_steps", "intervention_rate", "total_safety_cost", "final_eval",
                "best_eval", "steps_per_second"):
        assert key in summary
    assert summary["human_steps"] == steps.intervene.sum()
    assert json.loads((run / "summary.json").read_text()) == summary


def _cli(run_dir, steps, extra=()):
    return [sys.executable, "-m", "pvp_hitl.cli", "train", "--task", "minigrid-empty", "--algo", "pvp",
            "--steps", str(steps), "--seed", "3", "--out", str(run_dir), "--eval-every", "400",
            "--eval-episodes", "2", "--no-progress", *extra]


def test_a_run_killed_with_sigkill_resumes_to_the_uninterrupted_result(tmp_path):
    cfg_file = tmp_path / "cfg.toml"
    cfg_file.write_text('[learner]\nbatch_size = 32\ngradient_steps = 2\nlearning_starts = 20\n'
                        '[run]\ncheckpoint_every = 100\n')
    steps = 600  # killed past a checkpoint (> 10 KB of steps.csv: past step 250), resumed across the eval at 400
    full, killed = tmp_path / "full", tmp_path / "killed"
    subprocess.run(_cli(full, steps, ["--config", str(cfg_file)]), check=True, capture_output=True)
    proc = subprocess.Popen(_cli(killed, steps, ["--config", str(cfg_file)]), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:  # wait for a checkpoint and a few more logged steps, then kill
        if (killed / "checkpoint.pt").exists() and (killed / "steps.csv").stat().st_size > 10_000:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (killed / "summary.json").exists(), "the run finished before it could be killed"
    ckpt_step = json.loads(load_checkpoint(killed / "checkpoint.pt")["counters"])["step"]
    assert 0 < ckpt_step < steps
    subprocess.run([sys.executable, "-m", "pvp_hitl.cli", "train", "--resume", str(killed)], check=True,
                   capture_output=True)
    log = pd.read_csv(killed / "steps.csv")
    assert list(log.step) == list(range(steps))  # every step exactly once
    pd.testing.assert_frame_equal(log, pd.read_csv(full / "steps.csv"))
    assert _same_weights(_weights(full), _weights(killed))
    pd.testing.assert_frame_equal(pd.read_csv(killed / "eval.csv"), pd.read_csv(full / "eval.csv"))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_checkpoints_and_writes_the_summary_and_resume_logs_every_step_once(tmp_path, sig):
    steps, run = 600, tmp_path / "run"
    cfg_file = tmp_path / "cfg.toml"  # checkpoint_every stays at its default, 5000: no periodic checkpoint
    cfg_file.write_text("[learner]\nbatch_size = 32\ngradient_steps = 1\nlearning_starts = 20\n")
    proc = subprocess.Popen(_cli(run, steps, ["--config", str(cfg_file)]), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    wait_until(proc, lambda: lines(run / "steps.csv") > 150)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig.value  # 130, 143
    assert err.count("\n") == 1 and f"stopped by {sig.name}" in err and f"pvp-hitl train --resume {run}" in err
    summary = json.loads((run / "summary.json").read_text())
    stopped_at = summary["total_steps"]
    assert summary["stopped_by"] == sig.name and 150 <= stopped_at < steps
    assert json.loads(load_checkpoint(run / "checkpoint.pt")["counters"])["step"] == stopped_at
    assert list(pd.read_csv(run / "steps.csv").step) == list(range(stopped_at))
    subprocess.run([sys.executable, "-m", "pvp_hitl.cli", "train", "--resume", str(run)], check=True,
                   capture_output=True)
    assert list(pd.read_csv(run / "steps.csv").step) == list(range(steps))  # every step once
    summary = json.loads((run / "summary.json").read_text())
    assert summary["stopped_by"] is None and summary["total_steps"] == steps


def test_a_stop_signal_ends_a_simulated_run_at_its_episode_end_and_the_resumed_run_is_exact(tmp_path):
    cfg = small(steps=300, run={"checkpoint_every": 5000})
    train(cfg, tmp_path / "full")
    summary = train(cfg, tmp_path / "run", task=stop_at(140))
    assert summary["stopped_by"] == "SIGINT" and 140 <= summary["total_steps"] < 300
    log = pd.read_csv(tmp_path / "run" / "steps.csv")
    assert log.terminated.iloc[-1] or log.truncated.iloc[-1]  # it played on to the end of its episode
    resume(tmp_path / "run")
    for name in ("steps.csv", "eval.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "run" / name), pd.read_csv(tmp_path / "full" / name))
    assert _same_weights(_weights(tmp_path / "full"), _weights(tmp_path / "run"))


def test_a_second_stop_signal_stops_mid_episode_and_the_resumed_run_starts_the_next_one(tmp_path):
    run = tmp_path / "run"
    summary = train(small(steps=300, run={"checkpoint_every": 5000}), run, task=stop_at(144, times=2))
    assert summary["stopped_by"] == "SIGINT" and summary["total_steps"] == 144
    assert json.loads(load_checkpoint(run / "checkpoint.pt")["counters"])["mid_episode"]
    cut = pd.read_csv(run / "steps.csv").iloc[-1]
    assert not (cut.terminated or cut.truncated)
    resume(run)
    log = pd.read_csv(run / "steps.csv")
    assert list(log.step) == list(range(300))
    assert log.episode.iloc[144] == cut.episode + 1 and log.t.iloc[144] == 0  # the cut episode is abandoned


class WaitingPerson(HumanBase):
    """A person at a device who approves every proposal, and at step ``at`` is sent SIGINT while the device
    waits for their key (which never comes within 20 s)."""

    def __init__(self, at):
        self.at, self.steps, self.waited_out = at, 0, False

    def reset(self, *, seed=None):
        pass

    def act(self, observation, novice_action, state):
        self.steps += 1
        if self.steps == self.at:
            signal.raise_signal(signal.SIGINT)
            deadline = time.time() + 20
            while time.time() < deadline:  # the device's poll loop
                time.sleep(1 / 60)
            self.waited_out = True
        return Decision(False, novice_action)


def test_a_stop_signal_ends_the_wait_for_a_person_at_once_and_keeps_their_steps(tmp_path):
    cfg = small(steps=300, human={"kind": "keyboard"}, run={"checkpoint_every": 5000})
    person = WaitingPerson(at=57)
    summary = train(cfg, tmp_path / "run", human=person)
    assert not person.waited_out and summary["stopped_by"] == "SIGINT" and summary["total_steps"] == 56
    assert json.loads(load_checkpoint(tmp_path / "run" / "checkpoint.pt")["counters"])["step"] == 56
    assert list(pd.read_csv(tmp_path / "run" / "steps.csv").step) == list(range(56))


class NaNRewardLater(EmptyRandom6x6):
    """minigrid-empty whose task reward turns NaN after 300 steps (poisons the DQN baseline's loss)."""

    steps = 0

    def _step(self, action):
        obs, reward, terminated, truncated, info = super()._step(action)
        NaNRewardLater.steps += 1
        return obs, float("nan") if NaNRewardLater.steps > 300 else reward, terminated, truncated, info


def test_nan_in_a_loss_stops_the_run_and_keeps_the_last_good_checkpoint(tmp_path):
    cfg = small("dqn", steps=600, run={"checkpoint_every": 50})
    with pytest.raises(NonFiniteLoss, match="last good checkpoint"):
        train(cfg, tmp_path / "run", task=NaNRewardLater())
    state = load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert 0 < json.loads(state["counters"])["step"] <= 300
    assert all(torch.isfinite(v).all() for v in state["learner"]["q"].values())
    assert not (tmp_path / "run" / "summary.json").exists()


@pytest.mark.parametrize(
    "argv, message",
    [(["--task", "minigrid-empty", "--algo", "sacc", "--out", "X"], "invalid choice: 'sacc' (choose from 'pvp'"),
     (["--task", "minigrid-empty", "--algo", "td3", "--out", "X"], "needs a continuous action space"),
     (["--task", "minigrid-empty", "--steps", "0", "--out", "X"], "config key steps must be >= 1, got 0"),
     (["--task", "minigrid-mars", "--out", "X"], "unknown task 'minigrid-mars'")],
)
def test_bad_arguments_give_clear_errors(tmp_path, capsys, argv, message):
    argv = [a.replace("X", str(tmp_path / "run")) for a in argv]
    try:
        code = cli_main(["train", *argv])
    except SystemExit as exit_:
        code = exit_.code
    captured = capsys.readouterr()
    assert code != 0
    assert message in captured.out + captured.err


def test_resuming_from_an_unreadable_or_mismatched_checkpoint_is_an_error(tmp_path):
    run = tmp_path / "run"
    train(small(steps=250), run)
    (run / "checkpoint.pt").write_bytes(b"not a checkpoint")
    (run / "checkpoint.prev.pt").unlink()
    with pytest.raises(ValueError, match="(?s)cannot read checkpoint .*no good checkpoint is left"):
        resume(run)
    other = tmp_path / "other"
    train(small(steps=250, seed=5), other)
    os.replace(other / "checkpoint.pt", run / "checkpoint.pt")
    with pytest.raises(ValueError, match="different configuration"):
        resume(run)


def test_a_checkpoint_cannot_carry_code(tmp_path):
    import pickle

    class Evil:
        def __reduce__(self):
            return (os.system, ("echo pwned",))

    path = tmp_path / "checkpoint.pt"
    path.write_bytes(pickle.dumps(Evil()))
    with pytest.raises(ValueError, match="cannot read checkpoint"):
        load_checkpoint(path)


def test_starting_a_run_over_an_existing_one_is_refused(tmp_path):
    train(small(steps=100), tmp_path / "run")
    with pytest.raises(ValueError, match="already holds a run"):
        train(small(steps=100), tmp_path / "run")


def _noisy_highway():
    from pvp_hitl.tasks.highway import Highway

    return noisy_reward(Highway)()


@pytest.mark.parametrize("algo, reward_free", [("pvp", True), ("td3", False)])
def test_td3_learners_on_highway_are_reward_free_only_for_pvp(tmp_path, algo, reward_free):
    cfg = small(algo, task="highway", steps=160, learner={"batch_size": 16, "learning_starts": 20, "gradient_steps": 1,
                                                          "hidden": [32, 32]}, eval={"every": 0, "episodes": 1})
    train(cfg, tmp_path / "plain")
    train(cfg, tmp_path / "noisy", task=_noisy_highway())
    assert _same_weights(_weights(tmp_path / "plain"), _weights(tmp_path / "noisy")) == reward_free


def test_tensorboard_gets_loss_terms_q_values_takeover_rate_evaluations_and_hparams(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    train(small(steps=200, run={"tensorboard": True, "log_every": 50}), tmp_path / "run")
    events = list((tmp_path / "run" / "tb").glob("events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0
    acc = EventAccumulator(str(tmp_path / "run" / "tb"))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"loss/td", "loss/pv", "loss/loss", "train/takeover_rate", "eval_test/success_rate",
            "eval_val/success_rate", "eval_test/q_behavior", "eval_test/q_novice"} <= tags
    assert [e.step for e in acc.Scalars("loss/pv")] == [50, 100, 150, 200]
    hparams = list((tmp_path / "run" / "tb").rglob("events.out.tfevents.*"))
    assert len(hparams) >= 2  # add_hparams writes the resolved config into its own event file


def test_weights_and_biases_logs_offline_into_the_run_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_SILENT", "true")
    train(small(steps=120, run={"wandb": True, "log_every": 40}), tmp_path / "run")
    runs = list((tmp_path / "run" / "wandb").glob("offline-run-*"))
    assert len(runs) == 1 and list(runs[0].glob("*.wandb")) and list(runs[0].glob("*.wandb"))[0].stat().st_size > 0


class ThreadCountingEmpty(EmptyRandom6x6):
    """minigrid-empty that records torch's thread count on every step."""

    seen: list[int] = []

    def _step(self, action):
        ThreadCountingEmpty.seen.append(torch.get_num_threads())
        return super()._step(action)


def test_a_run_computes_on_one_thread_and_leaves_the_callers_thread_count(tmp_path):
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        ThreadCountingEmpty.seen = []
        train(small(steps=60, eval={"every": 0, "episodes": 1}), tmp_path / "run", task=ThreadCountingEmpty())
        assert ThreadCountingEmpty.seen and set(ThreadCountingEmpty.seen) == {1}
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


# -- the simulated human's imperfections in a run -----------------------------------------------------------------
TIRED = {"epsilon": 0.05, "epsilon_end": 0.3, "kappa": 0.1, "kappa_end": 0.5, "lapse_length": 3, "delay_end": 2}


class FailsAfter(EmptyRandom6x6):
    """minigrid-empty whose simulator fails at its 260th step (the run dies after its checkpoints)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.count = 0

    def _step(self, action):
        self.count += 1
        if self.count == 260:
            raise RuntimeError("simulator crashed")
        return super()._step(action)


def test_a_fatigued_lapsing_human_resumes_to_the_uninterrupted_run(tmp_path):
    cfg = small(steps=300, human=TIRED, eval={"every": 0, "episodes": 1}, run={"checkpoint_every": 50})
    train(cfg, tmp_path / "full")
    with pytest.raises(RuntimeError, match="simulator crashed"):
        train(cfg, tmp_path / "cut", task=FailsAfter())
    assert 0 < json.loads(load_checkpoint(tmp_path / "cut" / "checkpoint.pt")["counters"])["step"] < 260
    resume(tmp_path / "cut", task=EmptyRandom6x6())
    full, cut = pd.read_csv(tmp_path / "full" / "steps.csv"), pd.read_csv(tmp_path / "cut" / "steps.csv")
    pd.testing.assert_frame_equal(cut, full)
    # the ramp is over the run's 300 steps: the second half misses more than the first
    viol = full[full.violation_novice == 1]
    assert (viol.intervene[viol.step >= 150] == 0).mean() > (viol.intervene[viol.step < 150] == 0).mean()
    with pytest.raises(ValueError, match="fatigue .* ramps over the run's 300 steps; --steps 400 would change"):
        resume(tmp_path / "full", steps=400)


def test_the_human_flags_reach_the_config_and_bad_combinations_exit_2(tmp_path, capsys):
    from pvp_hitl.commands.train import config_from_args
    from pvp_hitl.commands.train import parser as _train_parser

    flags = ["--task", "highway", "--out", "X", "--kappa", "0.2", "--lapse-length", "5", "--kappa-end", "0.4",
             "--epsilon-end", "0.1", "--delay-end", "3", "--no-brake", "--action-noise", "teacher", "--action-sigma",
             "0.1", "--takeover-rule", "density", "--density-threshold", "0.02"]
    human = config_from_args(_train_parser().parse_args(flags)).human
    assert (human.lapse_length, human.kappa_end, human.epsilon_end, human.delay_end, human.no_brake,
            human.action_noise, human.action_sigma, human.takeover_rule, human.density_threshold) == \
        (5, 0.4, 0.1, 3, True, "teacher", 0.1, "density", 0.02)
    for argv, message in [(["--task", "minigrid-empty", "--no-brake"], "config key human.no_brake: no_brake True "
                            "applies to continuous actions; task 'minigrid-empty' is discrete"),
                          (["--task", "highway", "--kappa", "0.5", "--lapse-length", "1.5"],
                           "config key human.lapse_length 1.5 is shorter than 1/(1 - kappa) = 2")]:
        assert cli_main(["train", *argv, "--out", str(tmp_path / "run")]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err
        assert not (tmp_path / "run").exists()


class ScriptedPerson(HumanBase):
    """A person at a device who approves every proposal; ``stop_at``: at that step the device reports a stop
    (``stopped_by``: how), as the keyboard does for a lost display; counts ``idle`` (learning, evaluating) and
    ``episode_end`` calls; with ``log``, notes every 50 steps how many rows that steps.csv holds when the next
    step is asked for."""

    def __init__(self, stop_at=None, stopped_by="display_lost", log=None):
        self.stop_at, self.stopped_by, self.log = stop_at, stopped_by, log
        self.steps, self.idles, self.evaluating, self.ends, self.rows_seen = 0, 0, 0, 0, []

    def reset(self, *, seed=None):
        pass

    def act(self, observation, novice_action, state):
        if self.log is not None and self.steps % 50 == 0:
            self.rows_seen.append((self.steps, len(pd.read_csv(self.log))))
        self.steps += 1
        if self.steps == self.stop_at:
            raise StopRequested("the display went away", stopped_by=self.stopped_by)
        return Decision(False, novice_action)

    def idle(self, *, evaluating=False):
        if evaluating:
            self.evaluating += 1
        else:
            self.idles += 1

    def episode_end(self, record):
        self.ends += 1

    def request_stop(self, how):  # Interruptible: what a signal handler tells a device that waits for a person
        self.stop_requested = how


def test_a_persons_run_checkpoints_at_every_episode_end_and_writes_each_row_at_once(tmp_path, monkeypatch):
    from pvp_hitl.run.record import RunRecord

    saved = []
    original = RunRecord._save_checkpoint

    def spy(self):
        saved.append(self.counters["step"])
        original(self)

    monkeypatch.setattr(RunRecord, "_save_checkpoint", spy)
    person = ScriptedPerson(log=tmp_path / "run" / "steps.csv")
    train(small(steps=300, human={"kind": "keyboard"}, eval={"every": 0}), tmp_path / "run", human=person)
    log = pd.read_csv(tmp_path / "run" / "steps.csv")
    ended = (log.terminated == 1) | (log.truncated == 1)
    ends = [int(s) + 1 for s in log.step[ended] if s + 1 < 300]
    assert len(ends) >= 2 and saved == [*ends, 300]  # every episode end, then the final one
    assert person.ends == int(ended.sum())  # the window showed each end
    assert person.rows_seen == [(s, s) for s in range(0, 300, 50)]  # each row is in the file before the next step

    saved.clear()
    cfg = small(steps=300, human={"kind": "keyboard"}, eval={"every": 0}, run={"person_checkpoint_every": 1000})
    train(cfg, tmp_path / "sparse", human=ScriptedPerson())
    assert saved == [300]


def test_a_lost_display_stops_the_run_with_its_reason_a_checkpoint_and_resume_continues(tmp_path):
    cfg = small(steps=200, human={"kind": "keyboard"}, eval={"every": 0})
    summary = train(cfg, tmp_path / "run", human=ScriptedPerson(stop_at=31))
    assert (summary["stopped_by"], summary["total_steps"]) == ("display_lost", 30)
    assert json.loads(load_checkpoint(tmp_path / "run" / "checkpoint.pt")["counters"])["step"] == 30
    summary = resume(tmp_path / "run", human=ScriptedPerson())
    assert summary["stopped_by"] is None and summary["total_steps"] == 200
    assert list(pd.read_csv(tmp_path / "run" / "steps.csv").step) == list(range(200))


def test_the_persons_window_redraws_between_the_gradient_steps(tmp_path):
    from pvp_hitl.run.trainer import Trainer

    person, updates = ScriptedPerson(), []
    trainer = Trainer(small(steps=60, human={"kind": "keyboard"}, eval={"every": 0}), tmp_path / "run", human=person)
    update = trainer.learner.update
    trainer.learner.update = lambda batch: (updates.append(person.idles), update(batch))[1]
    trainer.run()
    assert len(updates) > 20 and person.idles == len(updates)
    assert updates == list(range(len(updates)))  # one redraw after each update, none elsewhere


def test_a_trainer_nobody_holds_is_freed_without_the_cycle_collector(tmp_path):
    """Its tasks go with it (MetaDrive's in-process simulator is freed with its task, and one per process)."""
    import gc
    import weakref

    from pvp_hitl.run.trainer import Trainer

    gc.collect()
    gc.disable()
    try:
        trainer = Trainer(small(steps=50), tmp_path / "run")
        trainer.run()
        gone = weakref.ref(trainer)
        del trainer
        assert gone() is None
    finally:
        gc.enable()


def test_an_in_process_evaluation_redraws_a_persons_window_before_each_of_its_actions(tmp_path):
    from pvp_hitl.run.trainer import Trainer

    person, seen = ScriptedPerson(), []
    cfg = small(steps=40, human={"kind": "keyboard"}, eval={"every": 20, "episodes": 1, "workers": 0})
    trainer = Trainer(cfg, tmp_path / "run", human=person)
    step = trainer.eval_task.step
    trainer.eval_task.step = lambda action: (seen.append(person.evaluating), step(action))[1]
    trainer.run()
    assert len(seen) > 4 and seen == list(range(1, len(seen) + 1))  # one tick before each evaluation action
    assert len(pd.read_csv(tmp_path / "run" / "eval.csv")) == 4  # two evaluations (step 20 and the final), 2 splits
