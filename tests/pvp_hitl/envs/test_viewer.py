"""``render_mode="human"`` (pvp_hitl.envs.viewer): the modes accepted, what the task is built with, and a window
that shows a frame scaled up (under SDL's dummy video driver)."""

import numpy as np
import pytest

from pvp_hitl.envs.viewer import FrameWindow, check_render_mode, present, task_render_mode


def test_render_modes_are_none_human_or_rgb_array_and_the_task_draws_rgb_for_both():
    assert [check_render_mode(m) for m in (None, "human", "rgb_array")] == [None, "human", "rgb_array"]
    assert [task_render_mode(m) for m in (None, "human", "rgb_array")] == [None, "rgb_array", "rgb_array"]
    with pytest.raises(ValueError, match="render_mode must be None, 'human' or 'rgb_array', got 'ansi'"):
        task_render_mode("ansi")


def test_present_returns_the_frame_without_a_window_and_shows_it_in_one():
    frame = np.zeros((4, 4, 3), np.uint8)
    shown = []
    window = type("W", (), {"show": lambda self, f: shown.append(f)})()
    assert present(frame, None) is frame and shown == []
    assert present(frame, window) is None and shown == [frame]


def test_a_window_scales_a_frame_to_at_least_min_width_and_follows_a_new_size(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    window = FrameWindow("test", min_width=100)
    window.show(None)  # nothing to show: no window yet
    assert window._screen is None
    frame = np.zeros((10, 30, 3), np.uint8)
    frame[:, :15] = 255
    window.show(frame)
    assert window._screen.get_size() == (90, 30)  # 100 // 30 = 3 times
    assert window._screen.get_at((10, 10))[:3] == (255, 255, 255) and window._screen.get_at((80, 10))[:3] == (0, 0, 0)
    window.show(np.zeros((8, 200, 3), np.uint8))
    assert window._screen.get_size() == (200, 8)  # wider than min_width: not scaled
    window.close()
    assert window._screen is None and not window._pygame.display.get_init()
    window.close()  # twice is harmless
