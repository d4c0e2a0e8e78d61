"""run.monitor_bound (``pvp-hitl train --monitor-bound``): the bound's anytime-valid verdicts logged after every
episode, a stop when the tight verdict becomes violated, resume rebuilding the monitor from steps.csv (issue #35)."""

import json

import numpy as np
import pandas as pd
import pytest

from analysis.bound import RECORDED, check
from pvp_hitl.cli import main as cli_main
from pvp_hitl.config import RunConfig
from pvp_hitl.run.bound_monitor import COLUMNS, EVERY, FILE, GROWTH, STOPPED_BY, RunMonitor
from pvp_hitl.run.trainer import resume, train
from pvp_hitl.tasks.minigrid import EmptyRandom6x6
from tests.pvp_hitl.run.stop_signals import stop_at

H = 144  # minigrid-empty's time limit


def _cfg(mode: str, steps: int = 300, **human) -> RunConfig:
    return RunConfig.from_dict({
        "task": "minigrid-empty", "algo": "pvp", "steps": steps, "seed": 0, "human": {"kappa": 0.0, "epsilon": 0.0,
                                                                                        **human},
        "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 2, "buffer_size": 5000},
        "eval": {"every": 0, "episodes": 2}, "run": {"checkpoint_every": 100, "progress": False,
                                                     "monitor_bound": mode}})


def _log(run) -> pd.DataFrame:
    return pd.read_csv(run / FILE, keep_default_na=False)


def test_an_honest_human_is_logged_after_every_episode_as_check_says_and_never_stops(tmp_path):
    run = tmp_path / "run"
    summary = train(_cfg("stop", kappa=0.3, epsilon=0.1), run)
    assert summary["stopped_by"] is None and summary["total_steps"] == 300
    assert summary["max_episode_steps"] == H
    log, steps = _log(run), pd.read_csv(run / "steps.csv")
    assert tuple(log.columns) == COLUMNS and (log.verdict != "violated").all()
    ends = steps.index[(steps.terminated == 1) | (steps.truncated == 1)]
    assert list(log.step) == [int(steps.step[i]) + 1 for i in ends]
    assert list(log.episodes) == list(range(1, len(ends) + 1))
    assert len(log) <= EVERY and list(log.bounds_at) == list(log.episodes)  # the bounds searched every episode
    for k, row in log.iterrows():  # after each episode: what check() says on the episodes so far
        rep = check(steps.iloc[: ends[k] + 1], gamma=0.99, kappa=0.3, epsilon=0.1, horizon=H, n_resamples=1)
        assert (row.verdict, row.decided_at or None) == (rep.tight.verdict, rep.tight.decided_at), k
        assert (row.margin_low, row.margin_high) == pytest.approx((rep.tight.margin.low, rep.tight.margin.high))
        assert (row.kappa_conditional, row.epsilon_in_control) == tuple(
            rep.conditional[c].verdict for c in ("kappa_conditional", "epsilon_in_control"))
    assert summary["bound_monitor"]["verdicts"]["tight"] == log.verdict.iloc[-1]
    assert summary["bound_monitor"]["horizon"] == H and summary["bound_monitor"]["mode"] == "stop"
    rep = check(run)  # the run records its time limit: the horizon of pvp-hitl bound
    assert rep.horizon == H and rep.horizon_source == RECORDED


def test_a_delayed_human_checked_as_kappa_0_stops_the_run_and_resume_continues_the_log(tmp_path):
    """A reaction delay of 2 lets violations through that kappa = 0 says never happen: after some
    inconclusive episodes the tight verdict becomes violated, the run stops there with its checkpoint and
    summary; a resumed run trains on to its steps (the verdict stays violated) and logs on."""
    run = tmp_path / "run"
    summary = train(_cfg("stop", steps=400, delay=2, epsilon=0.1), run)
    assert summary["stopped_by"] == STOPPED_BY and summary["total_steps"] < 400
    first = _log(run)
    at = summary["bound_monitor"]["decided_at"]["tight"]
    assert len(first) == at > 5 and first.verdict.iloc[-1] == "violated"
    assert (first.verdict.iloc[:-1] == "inconclusive").all()
    assert first.step.iloc[-1] == summary["total_steps"]  # it stopped at the episode end that decided it
    assert summary["final_eval"] is None and (run / "checkpoint.pt").exists() and (run / "weights.pt").exists()
    summary = resume(run)
    assert summary["stopped_by"] is None and summary["total_steps"] == 400
    log = _log(run)
    pd.testing.assert_frame_equal(log.iloc[: len(first)], first)
    assert len(log) > len(first) and (log.verdict.iloc[at - 1:] == "violated").all()
    assert summary["bound_monitor"]["decided_at"]["tight"] == at


@pytest.mark.parametrize("damage", ["none", "rows after the checkpoint", "deleted", "edited"])
def test_a_stopped_run_resumes_to_the_uninterrupted_monitor_log(tmp_path, damage):
    cfg = _cfg("log", kappa=0.3, epsilon=0.1)
    train(cfg, tmp_path / "full", task=EmptyRandom6x6())
    run = tmp_path / "run"
    stopped = train(cfg, run, task=stop_at(140))
    assert stopped["stopped_by"] == "SIGINT"
    path = run / FILE
    if damage == "rows after the checkpoint":  # a kill after the last checkpoint leaves rows the resume cuts
        path.write_text(path.read_text() + f"99,{stopped['total_steps'] + 7},99,holds,1,0,2,99,3,holds,holds\n")
    elif damage == "deleted":
        path.unlink()
    elif damage == "edited":  # the last row's verdict: the monitor rebuilt from steps.csv says otherwise
        *head, last = path.read_text().splitlines()
        cells = last.split(",")
        cells[3] = "violated" if cells[3] != "violated" else "holds"
        path.write_text("\n".join([*head, ",".join(cells)]) + "\n")
    resume(run, task=EmptyRandom6x6())
    assert path.read_text() == (tmp_path / "full" / FILE).read_text()


def test_an_episode_a_stop_cut_is_never_fed_to_the_monitor_and_resume_goes_on_after_it(tmp_path):
    run = tmp_path / "run"
    train(_cfg("log", kappa=0.3, epsilon=0.1), run, task=stop_at(60, times=2))  # stops mid-episode
    cut = pd.read_csv(run / "steps.csv").episode.iloc[-1]
    assert cut not in set(_log(run).episode)
    resume(run, task=EmptyRandom6x6())
    log, steps = _log(run), pd.read_csv(run / "steps.csv")
    finished = steps[(steps.terminated == 1) | (steps.truncated == 1)]
    assert list(log.episode) == list(finished.episode) and cut not in set(log.episode)
    assert list(log.episodes) == list(range(1, len(log) + 1))
    rep = check(run, n_resamples=1)  # drops the cut episode too, and says so
    assert rep.n_episodes == len(log) and any(f"episode(s) {cut} were cut by a stop" in n for n in rep.notes)
    assert (log.margin_low.iloc[-1], log.margin_high.iloc[-1]) == pytest.approx((rep.tight.margin.low,
                                                                                  rep.tight.margin.high))


def test_past_64_episodes_the_bounds_are_searched_as_the_episodes_grow_by_5_percent_and_stay_valid(tmp_path):
    """The bounds' search costs a pass over the history: after 64 episodes it runs when the count has grown by
    5 % (68, 72, ...) and when the verdict is decided; rows between carry the last bounds searched, which an
    anytime-valid sequence keeps valid (they only tighten)."""
    rng = np.random.default_rng(0)
    monitor = RunMonitor(_cfg("log", kappa=0.3, epsilon=0.1), 10, tmp_path)
    monitor.open(resume=False)
    rows, step = [], 0
    for episode in range(100):
        for t in range(10):
            i, cn, ch = (int(v) for v in rng.random(3) < (0.4, 0.5, 0.1))
            rec = {"t": t, "intervene": i, "violation_novice": cn, "violation_human": ch,
                   "violation_behavior": (1 - i) * cn + i * ch, "terminated": 0, "truncated": int(t == 9)}
            rows.append({"step": step, "episode": episode, **rec})
            monitor.record(rec, step=step, episode=episode)
            step += 1
    monitor.close()
    log, steps = _log(tmp_path), pd.DataFrame(rows)
    searched = sorted(set(log.bounds_at))
    assert searched[:EVERY] == list(range(1, EVERY + 1))
    assert all(b >= GROWTH * a for a, b in zip(searched[EVERY - 1:], searched[EVERY:], strict=False))
    assert searched[EVERY:] == [68, 72, 76, 80, 84, 89, 94, 99]
    for n in (70, 100):
        row = log.iloc[n - 1]
        rep = check(steps[steps.episode < row.bounds_at], gamma=0.99, kappa=0.3, epsilon=0.1, horizon=10,
                    n_resamples=1)
        assert (row.margin_low, row.margin_high) == pytest.approx((rep.tight.margin.low, rep.tight.margin.high))
        now = check(steps[steps.episode < n], gamma=0.99, kappa=0.3, epsilon=0.1, horizon=10, n_resamples=1)
        assert now.tight.margin.low >= row.margin_low - 1e-9 and now.tight.margin.high <= row.margin_high + 1e-9
        assert (row.verdict, row.margin) == (now.tight.verdict, pytest.approx(now.tight.margin.value))


def test_train_monitor_bound_flag_logs_and_stop_exits_1_naming_the_monitor(tmp_path, capsys):
    common = ["--task", "minigrid-empty", "--steps", "300", "--delay", "2", "--eval-every", "0", "--no-progress",
              "--set", "learner.learning_starts=20", "--set", "learner.batch_size=32", "--set",
              "learner.gradient_steps=1", "--set", "eval.episodes=1"]
    assert cli_main(["train", *common, "--out", str(tmp_path / "log"), "--monitor-bound"]) == 0
    assert RunConfig.load(tmp_path / "log" / "config.toml").run.monitor_bound == "log"
    assert (_log(tmp_path / "log").verdict == "violated").any()  # logged, not stopped
    capsys.readouterr()
    assert cli_main(["train", *common, "--out", str(tmp_path / "stop"), "--monitor-bound", "stop"]) == 1
    err = capsys.readouterr().err
    assert "stopped by the bound monitor" in err and "violated" in err and FILE in err
    assert json.loads((tmp_path / "stop" / "summary.json").read_text())["stopped_by"] == STOPPED_BY
    assert cli_main(["train", "--resume", str(tmp_path / "stop"), "--monitor-bound", "off"]) == 2
    assert "--monitor-bound would change it" in capsys.readouterr().err
