"""KeyboardHuman (:mod:`human_models.devices.keyboard`): one key map for every task, discrete keys answer one step
each, continuous keys ramp and take over while held."""

from __future__ import annotations

import time

import numpy as np
import pytest

import pvp_hitl
from human_models import Decision
from human_models.devices import KeyboardHuman
from tests.human_models.device_fakes import FakeContinuousTask, FakeDiscreteTask
from tests.human_models.devices.headless import after, press, pygame, release


@pytest.mark.parametrize("key", [pygame.K_RETURN, pygame.K_KP_ENTER])
def test_approve_key_does_not_intervene(devices, key):
    human = devices(task=FakeDiscreteTask())
    press(key)
    assert human.act(None, 3, None) == Decision(False, 3)


@pytest.mark.parametrize(
    ("key", "action"),
    [(pygame.K_LEFT, 0), (pygame.K_RIGHT, 1), (pygame.K_UP, 2), (pygame.K_p, 3), (pygame.K_d, 4),
     (pygame.K_t, 5)],
)
def test_action_keys_take_over(devices, key, action):
    human = devices(task=FakeDiscreteTask())
    press(key)
    assert human.act(None, 6, None) == Decision(True, action)


def test_queued_keys_answer_one_step_each_and_other_input_is_ignored(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_x, pygame.K_UP)
    release(pygame.K_UP)
    press(pygame.K_t, pygame.K_RETURN)
    assert [human.act(None, 1, None) for _ in range(3)] == [Decision(True, 2), Decision(True, 5),
                                                             Decision(False, 1)]
    assert human.steps == 3 and human.takeover_rate == pytest.approx(2 / 3)


def test_steering_with_takeover_key_intervenes_with_the_right_sign(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    novice = np.array([0.3, -0.2], dtype=np.float32)
    press(pygame.K_RIGHT, pygame.K_LSHIFT)
    d = human.act(None, novice, None)
    assert d.intervene and d.action.shape == (2,) and d.action.dtype == np.float32
    assert d.action[0] > 0 and d.action[1] == 0
    release(pygame.K_RIGHT)
    press(pygame.K_LEFT)
    for _ in range(6):
        d = human.act(None, novice, None)
    assert d.intervene and d.action[0] == pytest.approx(-1.0)


def test_values_ramp_while_held_and_without_takeover_the_keyboard_action_is_still_proposed(devices):
    human = devices(task=FakeContinuousTask(), fps=None, increment=0.25)
    press(pygame.K_RIGHT, pygame.K_UP)  # right + accelerate
    steer = [human.act(None, np.zeros(2), None) for _ in range(5)]
    assert [d.intervene for d in steer] == [False] * 5
    assert [float(d.action[0]) for d in steer] == [0.25, 0.5, 0.75, 1.0, 1.0]
    assert [float(d.action[1]) for d in steer] == [0.25, 0.5, 0.75, 1.0, 1.0]
    release(pygame.K_RIGHT, pygame.K_UP)
    press(pygame.K_DOWN, pygame.K_SPACE)
    d = human.act(None, np.zeros(2), None)
    assert d.intervene and d.action.tolist() == [0.75, 0.75]  # both ramp down by one increment
    release(pygame.K_SPACE)
    assert not human.act(None, np.zeros(2), None).intervene
    human.reset()
    assert human.act(None, np.zeros(2), None).action.tolist() == [0.0, -0.25]  # Down still held
    assert human.takeover_rate == pytest.approx(1 / 8)


def test_key_releases_during_pause_are_tracked(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    press(pygame.K_RIGHT, pygame.K_SPACE, pygame.K_F1)
    release(pygame.K_RIGHT, pygame.K_SPACE)
    press(pygame.K_F1)
    d = human.act(None, np.zeros(2), None)
    assert not d.intervene and d.action.tolist() == [0.0, 0.0]


def test_keyboard_by_name_in_make_novice_env(devices):
    env = pvp_hitl.make_novice_env("minigrid-empty", human={"kind": "keyboard", "allow_headless": True},
                                   render_mode="rgb_array")
    try:
        assert isinstance(env.human, KeyboardHuman)
        env.reset(seed=1)
        pygame.event.clear()
        press(pygame.K_RETURN)
        assert env.step(2)[4]["intervene"] is False
    finally:
        env.human.close()
        env.close()


def test_one_key_map_a_key_means_one_thing_or_nothing_on_every_task():
    from human_models.devices import keyboard
    from human_models.devices.base import PAUSE_AT_END_KEYS, PAUSE_KEYS

    continuous_only = keyboard.TAKEOVER_KEYS | keyboard.THROTTLE_DOWN_KEYS
    arrows = keyboard.STEER_LEFT_KEYS | keyboard.STEER_RIGHT_KEYS | keyboard.THROTTLE_UP_KEYS
    assert not set(keyboard.DISCRETE_KEYS) & continuous_only  # no MiniGrid key drives on highway
    assert set(keyboard.DISCRETE_KEYS) & arrows == arrows  # the arrows move the agent on both
    control = PAUSE_KEYS | PAUSE_AT_END_KEYS | {pygame.K_ESCAPE}
    assert not control & (set(keyboard.DISCRETE_KEYS) | continuous_only | arrows)


def test_p_picks_up_on_minigrid(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_p)
    assert human.act(None, 0, None) == Decision(True, 3)


def test_p_is_no_pause_on_highway(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    press(pygame.K_p)
    timer = after(1.0, pygame.K_F1)  # would end a pause
    start = time.perf_counter()
    assert human.act(None, np.zeros(2), None).intervene is False
    assert time.perf_counter() - start < 0.9
    timer.join()

