"""The pacing (:mod:`human_models.devices.pacing`): pause, the fps, the countdown, the episode end, idle redraws while
the novice learns and the window during an evaluation in the training process."""

from __future__ import annotations

import time

import numpy as np
import pytest

from human_models import Decision, StopRequested
from tests.human_models.device_fakes import FakeContinuousTask, FakeDiscreteTask
from tests.human_models.devices.headless import TIMEOUT, after, in_thread, press, pygame


def test_discrete_pause_ignores_action_keys_until_resumed(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_F1, pygame.K_UP, pygame.K_F1, pygame.K_RETURN)  # Up arrives while paused
    assert human.act(None, 0, None) == Decision(False, 0)


def test_escape_works_while_paused(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_PAUSE, pygame.K_ESCAPE)
    with pytest.raises(StopRequested):
        human.act(None, 0, None)


def test_fps_paces_continuous_steps(devices):
    human = devices(task=FakeContinuousTask(), fps=40.0)
    start = time.perf_counter()
    for _ in range(5):
        human.act(None, np.zeros(2), None)
    assert time.perf_counter() - start >= 4 / 40 * 0.8


def test_pause_blocks_until_pressed_again(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    press(pygame.K_F1)
    thread, out = in_thread(lambda: human.act(None, np.zeros(2), None))
    time.sleep(0.3)
    assert thread.is_alive(), "act returned while paused"
    press(pygame.K_F1)
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "act stayed paused after the second press"
    assert out["value"].intervene is False


def test_esc_while_an_episode_end_is_shown_is_raised_by_the_next_act(devices):
    human = devices(task=FakeContinuousTask(), fps=None, end_hold=0.2)
    press(pygame.K_ESCAPE)
    start = time.perf_counter()
    human.episode_end({"cost": 1.0, "success": False, "truncated": False})  # returns: shows, then keeps the stop
    assert time.perf_counter() - start < TIMEOUT
    with pytest.raises(StopRequested):
        human.act(None, np.zeros(2), None)


def test_f2_pauses_at_the_episode_end_until_f1(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    press(pygame.K_F2)
    human.act(None, np.zeros(2), None)
    assert human._pause_at_end
    timer = after(0.4, pygame.K_F1)
    start = time.perf_counter()
    human.episode_end({"success": True})
    assert time.perf_counter() - start >= 0.35 and not human._pause_at_end  # paused until F1
    timer.join()
    start = time.perf_counter()
    human.episode_end({"success": True})  # once only
    assert time.perf_counter() - start < 0.3


def test_the_countdown_holds_the_first_step_of_each_continuous_episode(devices):
    human = devices(task=FakeContinuousTask(), fps=None, countdown=0.3)
    for _ in range(2):
        human.reset()
        start = time.perf_counter()
        human.act(None, np.zeros(2), None)
        assert time.perf_counter() - start >= 0.25
        start = time.perf_counter()
        human.act(None, np.zeros(2), None)
        assert time.perf_counter() - start < 0.25


def test_idle_redraws_at_its_own_rate_and_leaves_the_keys_to_act(devices):
    from human_models.devices.base import IDLE_HZ

    human = devices(task=FakeDiscreteTask())
    press(pygame.K_RETURN)
    human.act(None, 1, None)
    press(pygame.K_UP)  # pressed while the novice learns
    drawn = len(human.window.frame_times)
    start = time.perf_counter()
    while time.perf_counter() - start < 0.3:
        human.idle()
    frames = len(human.window.frame_times) - drawn
    assert 2 <= frames <= 0.3 * IDLE_HZ + 2
    assert "learning" in human._hud_lines()[1]
    assert human.act(None, 1, None) == Decision(True, 2)  # the key answers the next step


def _evaluate(human, actions: int = 1) -> int:
    """``actions`` evaluation actions' ticks (``idle(evaluating=True)``), then more until a frame is drawn;
    returns how many frames were drawn."""
    drawn = len(human.window.frame_times)
    deadline = time.monotonic() + TIMEOUT  # a guard against a hang, not a timing assertion
    for _ in range(actions):
        human.idle(evaluating=True)
    while len(human.window.frame_times) == drawn and time.monotonic() < deadline:
        human.idle(evaluating=True)
    return len(human.window.frame_times) - drawn


def test_an_evaluation_redraws_the_window_says_so_and_no_key_answers_the_next_step(devices):
    from human_models.devices.window import FRAME_H, HIGHLIGHT

    human = devices(task=FakeDiscreteTask())
    press(pygame.K_RETURN)
    human.act(None, 1, None)
    press(pygame.K_LEFT, pygame.K_t)  # pressed during the evaluation: not the next step's answer
    assert _evaluate(human, actions=3) == 1
    assert human.phase == "evaluating" and human.evaluation_steps >= 3
    assert "evaluating the novice alone" in human._hud_lines()[1]
    pixels = pygame.surfarray.array3d(human.window.screen).swapaxes(0, 1)
    assert np.all(pixels[:FRAME_H] == HIGHLIGHT, axis=-1).any()  # the EVALUATING banner on the (black) frame
    press(pygame.K_RETURN)
    assert human.act(None, 1, None) == Decision(False, 1)  # Left and T were dropped: Enter answers
    assert human.phase == "act" and "novice proposes" in human._hud_lines()[1]


@pytest.mark.parametrize("stop, stopped_by", [(pygame.KEYDOWN, "human"), (pygame.QUIT, "window_closed")],
                         ids=["Esc", "close button"])
def test_a_stop_during_an_evaluation_lets_it_finish_redrawing_and_stops_at_the_next_act(devices, stop, stopped_by):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_RETURN)
    human.act(None, 1, None)
    pygame.event.post(pygame.event.Event(stop, key=pygame.K_ESCAPE))
    assert _evaluate(human) == 1  # no raise: the evaluation goes on
    assert "the run stops after it" in human._hud_lines()[1]
    assert _evaluate(human) == 1  # and the window still redraws
    press(pygame.K_RETURN)  # an answer waiting: the stop comes first
    with pytest.raises(StopRequested) as raised:
        human.act(None, 1, None)
    assert raised.value.stopped_by == stopped_by
    assert human.act(None, 1, None) == Decision(False, 1)  # once only


def test_f1_during_an_evaluation_pauses_at_the_next_act(devices):
    human = devices(task=FakeContinuousTask(), fps=None)
    human.act(None, np.zeros(2), None)
    press(pygame.K_F1)
    _evaluate(human)
    assert "F1: the run pauses after it" in human._hud_lines()[1]
    paused = []
    original = human._pause
    human._pause = lambda: (paused.append(human.phase), original())[0]
    press(pygame.K_F1)  # resumes the pause the next act enters
    human.act(None, np.zeros(2), None)
    assert paused == ["act"] and not human._paused


def test_a_lost_display_during_an_evaluation_stops_the_redraws_and_the_next_act(devices, monkeypatch):
    from human_models.devices import x11

    human = devices(task=FakeDiscreteTask())
    monkeypatch.setitem(x11._state, "lost", x11.DISPLAY_LOST)
    monkeypatch.setattr(human.window, "watched", True)
    human.idle(evaluating=True)  # never raises
    drawn = len(human.window.frame_times)
    human.idle(evaluating=True)
    assert len(human.window.frame_times) == drawn  # nothing drawn on a lost display
    with pytest.raises(StopRequested) as stop:
        human.act(None, 0, None)
    assert stop.value.stopped_by == "display_lost"

