"""A device human driven end to end through the novice env (MiniGrid and highway), headless: the device, the env's
step record and the task's frames together.

Here rather than beside the devices: highway's viewer leaves pygame's display in a state where a device window
opened afterwards cannot be drawn from another thread (``EGL_BAD_ACCESS``), which some device tests do.
"""

from __future__ import annotations

import numpy as np
import pytest

import pvp_hitl
from human_models import StopRequested
from human_models.devices import KeyboardHuman
from tests.human_models.devices.headless import press, pygame, release


def _keyboard(**kwargs) -> KeyboardHuman:
    return KeyboardHuman(allow_headless=True, **{"countdown": 0, "end_hold": 0, **kwargs})


def test_minigrid_end_to_end_through_the_novice_env():
    human = _keyboard()
    env = pvp_hitl.make_novice_env("minigrid-empty", human=human, seed=0, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        pygame.event.clear()
        press(pygame.K_UP, pygame.K_RETURN, pygame.K_t)
        records = [env.step(a)[4] for a in (0, 1, 0)]
        assert [r["intervene"] for r in records] == [True, False, True]
        assert [r["action_behavior"] for r in records] == [2, 1, 5]
        assert [r["action_human"] for r in records] == [2, 1, 5]
        assert [r["takeover_start"] for r in records] == [True, False, True]
        assert human.frame_available and human.takeover_rate == pytest.approx(2 / 3)
        press(pygame.K_ESCAPE)
        with pytest.raises(StopRequested):
            env.step(0)
        assert env.core.t == 3  # the stopped step was never applied
    finally:
        env.close()


def test_highway_end_to_end_through_the_novice_env():
    human = _keyboard(fps=None)
    env = pvp_hitl.make_novice_env("highway", human=human, seed=0, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        pygame.event.clear()
        press(pygame.K_RIGHT, pygame.K_LSHIFT)
        record = env.step(np.zeros(2, dtype=np.float32))[4]
        assert record["intervene"] and record["action_behavior"][0] > 0
        release(pygame.K_LSHIFT)
        record = env.step(np.zeros(2, dtype=np.float32))[4]
        assert not record["intervene"] and record["action_human"][0] > 0
    finally:
        env.close()

