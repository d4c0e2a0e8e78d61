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
