"""DeviceHuman (:mod:`human_models.devices.base`): the Human protocol, binding a task, act() on discrete and continuous
tasks, a stop requested by a signal, and the device driven end to end through the novice env; the package's factory."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import pytest

from human_models import Decision, Human, StopRequested
from human_models.devices import KeyboardHuman, make_device_human
from tests.human_models.device_fakes import FakeContinuousTask, FakeDiscreteTask
from tests.human_models.devices.headless import TIMEOUT, in_thread, press, pygame


def test_devices_follow_the_protocol_and_open_no_window_before_bind():
    pygame.display.quit()
    human = KeyboardHuman(allow_headless=True)
    assert isinstance(human, Human)
    assert not pygame.display.get_init()  # lazy: nothing opened yet
    with pytest.raises(RuntimeError, match="bind"):
        human.act(None, 0, None)
    human.close()


def test_make_device_human_binds_and_rejects_unknown_kinds(devices):
    human = make_device_human("keyboard", FakeDiscreteTask(), fps=None, allow_headless=True)
    try:
        assert isinstance(human, KeyboardHuman) and human.task is not None
        assert pygame.display.get_surface() is not None
    finally:
        human.close()
    with pytest.raises(ValueError, match="keyboard"):
        make_device_human("wheel", FakeDiscreteTask())


def test_unsupported_action_space_is_refused(devices):
    task = FakeContinuousTask()
    task.action_space = gym.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
    with pytest.raises(ValueError, match="unsupported action space"):
        devices(task=task)


def test_discrete_act_blocks_until_a_key_and_never_auto_intervenes(devices):
    human = devices(task=FakeDiscreteTask())
    thread, out = in_thread(lambda: human.act(None, 4, None))
    time.sleep(0.3)
    assert thread.is_alive(), "act returned without any key press"
    press(pygame.K_RETURN)
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "act did not return after the approve key"
    assert out == {"value": Decision(False, 4)}


def test_a_stop_requested_while_act_waits_for_a_key_ends_the_wait_with_that_stop(devices):
    """A signal handler calls request_stop: the wait for a key ends at its next poll with the signal's name."""
    human = devices(task=FakeDiscreteTask())
    thread, out = in_thread(lambda: human.act(None, 4, None))
    time.sleep(0.3)
    assert thread.is_alive(), "act returned without any key press"
    human.request_stop("SIGINT")
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "the wait went on after request_stop"
    assert isinstance(out.get("error"), StopRequested) and out["error"].stopped_by == "SIGINT"
    assert "stopped by SIGINT" in str(out["error"])


def test_continuous_act_does_not_block(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    start = time.perf_counter()
    decision = human.act(None, np.zeros(2), None)
    assert time.perf_counter() - start < 1.0
    assert decision.intervene is False and decision.action.tolist() == [0.0, 0.0]


def test_steering_index_puts_steering_second(devices):
    human = devices(task=FakeContinuousTask(), fps=None, steering_index=1)
    press(pygame.K_LEFT)
    assert human.act(None, np.zeros(2), None).action.tolist() == [0.0, -0.25]

