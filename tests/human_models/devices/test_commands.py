"""The commands every device reads (:mod:`human_models.devices.commands`): Esc, the close button and a lost display
raise StopRequested, each with its own ``stopped_by``."""

from __future__ import annotations

import numpy as np
import pytest

from human_models import StopRequested
from tests.human_models.device_fakes import FakeContinuousTask, FakeDiscreteTask
from tests.human_models.devices.headless import press, pygame


@pytest.mark.parametrize("task_cls", [FakeDiscreteTask, FakeContinuousTask])
def test_escape_and_closing_the_window_raise_stop_requested(devices, task_cls):
    human = devices(task=task_cls(), fps=None)
    press(pygame.K_ESCAPE)
    with pytest.raises(StopRequested):
        human.act(None, np.zeros(2) if task_cls is FakeContinuousTask else 0, None)
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    with pytest.raises(StopRequested):
        human.act(None, np.zeros(2) if task_cls is FakeContinuousTask else 0, None)


def test_a_stop_says_how_esc_and_the_close_button_differ(devices):
    human = devices(task=FakeDiscreteTask())
    press(pygame.K_ESCAPE)
    with pytest.raises(StopRequested) as esc:
        human.act(None, 0, None)
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    with pytest.raises(StopRequested) as closed:
        human.act(None, 0, None)
    assert (esc.value.stopped_by, closed.value.stopped_by) == ("human", "window_closed")


def test_a_lost_display_raises_display_lost_at_the_next_act(devices, monkeypatch):
    from human_models.devices import x11

    human = devices(task=FakeDiscreteTask())
    monkeypatch.setitem(x11._state, "lost", x11.DISPLAY_LOST)
    monkeypatch.setattr(human.window, "watched", True)
    human.idle()  # never raises: the next act() does
    with pytest.raises(StopRequested) as stop:
        human.act(None, 0, None)
    assert stop.value.stopped_by == "display_lost"

