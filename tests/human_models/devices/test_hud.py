"""The HUD and overlays (:mod:`human_models.devices.hud`): the task's frame or a placeholder, the task's state line and
action names, a HUD that fits the window, the novice's proposal drawn where the task puts the agent."""

from __future__ import annotations

import numpy as np
import pytest

from human_models import StopRequested
from human_models.devices import KeyboardHuman
from tests.human_models.device_fakes import FakeContinuousTask, FakeDiscreteTask
from tests.human_models.devices.headless import press, pygame


def test_placeholder_without_rgb_frame(devices):
    human = devices(task=FakeContinuousTask(frame=False), fps=None)
    human.act(None, np.zeros(2), None)
    assert not human.frame_available
    assert any("render_mode='rgb_array'" in line for line in human._hud_lines())


def test_the_hud_shows_the_tasks_line_about_the_state(monkeypatch):
    task = FakeContinuousTask()
    human = KeyboardHuman(task, fps=None, countdown=0, allow_headless=True)
    human.reset()
    human.act(None, np.zeros(2, dtype=np.float32), 23.5)
    assert "speed 23.5 m/s" in human._hud_lines()[0]
    human.close()


def test_the_hud_names_a_discrete_proposal_by_the_tasks_declared_action_names(devices):
    from pvp_hitl.tasks.minigrid import ACTION_NAMES, MiniGridTask

    named = FakeDiscreteTask()
    named.action_names = MiniGridTask.action_names
    human = devices(task=named, fps=None)
    human._novice_action = 2
    assert ACTION_NAMES[2] == "forward" and "novice proposes: forward (2)" in human._hud_lines()[1]
    human = devices(task=FakeDiscreteTask(), fps=None)  # declares no names: the index alone
    human._novice_action = 2
    assert "novice proposes: 2 " in human._hud_lines()[1]


def test_the_hud_fits_the_720_pixel_window_and_names_the_keys(devices):
    from human_models.devices.window import HUD_LINES, WIDTH, wrap

    for task in (FakeDiscreteTask(), FakeContinuousTask()):
        human = devices(task=task, fps=None)
        human._state_line = "speed 29.9 m/s (108 km/h)"  # highway's line
        human.episode, human.steps, human._ep_steps, human._pause_at_end = 1234, 123456, 12345, True
        human._novice_action = 0 if task.discrete else np.zeros(2)
        rows = [row for line in human._hud_lines() for row in wrap(human.window.font, line, WIDTH - 16)]
        assert len(rows) <= HUD_LINES and all(human.window.font.size(r)[0] <= WIDTH - 16 for r in rows)
        assert "Esc stop" in " ".join(rows) and "F1/Pause pause" in " ".join(rows)


@pytest.mark.parametrize("pose", [None, (0.5, 0.5, 0.0)], ids=["no pose", "pose"])
def test_the_novice_proposal_is_drawn_where_the_task_puts_the_agent(devices, pose):
    from human_models.devices.window import NOVICE

    task = FakeDiscreteTask()
    task.screen_pose = lambda state: pose
    human = devices(task=task)
    press(pygame.K_RETURN)
    human.act(None, 2, "a state")
    pixels = pygame.surfarray.array3d(human.window.screen).swapaxes(0, 1)
    drawn = bool(np.all(pixels[:420] == NOVICE, axis=-1).any())
    assert drawn == (pose is not None)


class _StoppedWhileRendering(FakeDiscreteTask):
    def render(self) -> np.ndarray:
        raise StopRequested("stopped by SIGTERM", stopped_by="SIGTERM")  # the signal handler's raise


def test_a_stop_raised_during_the_render_is_not_taken_for_a_task_without_frames(devices):
    """The render's ``except Exception`` (a task without rgb frames) once swallowed a signal's stop, and the
    wait for a key that followed never ended (the real-window SIGINT/SIGTERM hang of issue 33)."""
    human = devices(task=FakeDiscreteTask())
    human.task = _StoppedWhileRendering()
    with pytest.raises(StopRequested, match="SIGTERM"):
        human.act(None, 0, None)

