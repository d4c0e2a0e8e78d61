"""The MetaDrive simulator (pvp_hitl/tasks/metadrive/sim.py): a second task's simulator in a child process gives
the same results; the road samples; the offline switch."""

from __future__ import annotations

import numpy as np
import pytest

from pvp_hitl.tasks import make_task


def test_a_second_task_runs_its_simulator_in_a_child_process_with_the_same_results(task):
    other = make_task("metadrive")
    try:
        assert task.in_process and not other.in_process
        traces = []
        for t in (task, other):
            obs, _ = t.reset(seed=task.test_seeds[4])
            trace = [obs]
            for _ in range(15):
                obs, *_ = t.step(t.expert(t.state()))
                trace.append(obs)
            traces.append(np.stack(trace))
        np.testing.assert_array_equal(traces[0], traces[1])
        with pytest.raises(ValueError, match="process"):
            make_task("metadrive", process="thread")
    finally:
        other.close()


class _Lane:
    def __init__(self, length: float) -> None:
        self.length = length


def test_the_road_is_sampled_every_step_from_behind_the_ego_to_ahead_across_segments():
    from pvp_hitl.tasks.metadrive.sim import _samples

    first, second = _Lane(20.0), _Lane(100.0)
    rows = _samples([(first, -1.75, 5.25), (second, -2.0, 2.0)], long0=10.0)
    along = [local + (0.0 if lane is first else first.length) for lane, local, *_ in rows]
    np.testing.assert_allclose(along, np.arange(6.0, 50.0 + 1e-9, 2.0))  # 4 m behind to 40 m ahead, every 2 m
    assert [r[0] for r in rows] == [first] * 8 + [second] * 15  # past the first lane's end: the next segment
    assert rows[0][2:] == (-1.75, 5.25) and rows[-1][2:] == (-2.0, 2.0)
    assert len(_samples([(first, 0.0, 1.0)], long0=10.0)) == 23  # the last segment runs on past its end


def test_offline_is_asked_by_argument_or_by_the_environment_variable(monkeypatch):
    from pvp_hitl.tasks.metadrive.sim import OFFLINE_ENV, offline_requested

    monkeypatch.delenv(OFFLINE_ENV, raising=False)
    assert not offline_requested() and offline_requested(True)
    for value, on in (("1", True), ("yes", True), (" On ", True), ("0", False), ("", False), ("no", False)):
        monkeypatch.setenv(OFFLINE_ENV, value)
        assert offline_requested() == on, value
        assert offline_requested(False) is False  # the argument wins
