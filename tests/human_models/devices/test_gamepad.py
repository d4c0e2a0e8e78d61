"""GamepadHuman (:mod:`human_models.devices.gamepad`), driven with a stand-in joystick."""

from __future__ import annotations

import time

import numpy as np
import pytest

import pvp_hitl
from human_models import Decision
from human_models.devices import GamepadHuman, make_device_human
from tests.human_models.device_fakes import FakeContinuousTask, FakeDiscreteTask, FakeJoystick
from tests.human_models.devices.headless import TIMEOUT, in_thread, pygame


def test_gamepad_without_joystick_raises_at_construction(monkeypatch):
    monkeypatch.setattr(pygame.joystick, "get_count", lambda: 0)
    with pytest.raises(RuntimeError, match="no gamepad/joystick found"):
        GamepadHuman(allow_headless=True)
    with pytest.raises(RuntimeError, match="no gamepad/joystick found"):
        make_device_human("gamepad", FakeContinuousTask(), allow_headless=True)
    with pytest.raises(RuntimeError, match="no gamepad/joystick found"):
        pvp_hitl.make_novice_env("minigrid-empty", human={"kind": "gamepad", "allow_headless": True})


def test_gamepad_continuous_sticks_and_takeover_button(devices):
    js = FakeJoystick()
    human = devices(GamepadHuman, task=FakeContinuousTask(), fps=None, joystick=js)
    js.axes[0], js.axes[1] = 0.55, -1.0  # right, stick pushed up
    d = human.act(None, np.zeros(2), None)
    assert not d.intervene and d.action == pytest.approx([0.5, 1.0])
    js.axes[0], js.buttons[5] = 0.05, 1  # inside the dead zone; RB held
    d = human.act(None, np.zeros(2), None)
    assert d.intervene and d.action == pytest.approx([0.0, 1.0])


def test_gamepad_discrete_buttons_and_dpad(devices):
    js = FakeJoystick()
    human = devices(GamepadHuman, task=FakeDiscreteTask(), joystick=js)
    js.hat = (0, 1)
    assert human.act(None, 0, None) == Decision(True, 2)
    js.hat, js.buttons[0] = (0, 0), 1
    assert human.act(None, 6, None) == Decision(False, 6)
    thread, out = in_thread(lambda: human.act(None, 6, None))  # A still held: not a new press
    time.sleep(0.2)
    assert thread.is_alive()
    js.buttons[0], js.buttons[2] = 0, 1
    thread.join(TIMEOUT)
    assert out == {"value": Decision(True, 5)}

