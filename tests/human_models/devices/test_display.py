"""The display check (:mod:`human_models.devices.display`): no device without a real display, and a SIGTERM stays a
signal (SDL's handler off)."""

from __future__ import annotations

import pytest

import pvp_hitl
from human_models.devices import GamepadHuman, KeyboardHuman, make_device_human
from tests.human_models.device_fakes import FakeContinuousTask, FakeDiscreteTask, FakeJoystick
from tests.human_models.devices.headless import pygame


@pytest.mark.parametrize("make", [
    lambda: KeyboardHuman(),
    lambda: KeyboardHuman(FakeDiscreteTask()),
    lambda: GamepadHuman(joystick=FakeJoystick()),
    lambda: make_device_human("keyboard", FakeContinuousTask()),
    lambda: pvp_hitl.make_novice_env("minigrid-empty", human="keyboard"),
], ids=["keyboard", "keyboard-bound", "gamepad", "by-kind", "novice-env"])
def test_a_device_without_a_real_display_raises_at_construction(make):
    """The dummy driver (as pygame's fallback without a display) shows nobody anything: act() would
    wait forever at 0 steps. Construction refuses unless allow_headless=True."""
    pygame.display.quit()
    with pytest.raises(RuntimeError, match="no real display.*allow_headless=True"):
        make()
    assert not pygame.display.get_init()  # nothing left open


_SIGTERM_SCRIPT = """
import os, signal, sys, time
os.environ["SDL_VIDEODRIVER"] = "dummy"
from tests.human_models.device_fakes import FakeDiscreteTask  # python -c puts the working directory, the root, first
from human_models import StopRequested
from human_models.devices import KeyboardHuman
human = KeyboardHuman(FakeDiscreteTask(), fps=None, allow_headless=True)
os.kill(os.getpid(), signal.SIGTERM)
time.sleep(0.5)
try:
    human._handle()
except StopRequested:
    print("StopRequested")
    sys.exit(0)
print("no stop")
"""


def test_sigterm_is_not_turned_into_the_human_stopping():
    """SDL's own SIGTERM handler posts QUIT, read as a closed window -> StopRequested -> the trainer
    records stopped_by_human. With the device, a SIGTERM must end the process as a signal."""
    import signal
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    proc = subprocess.run([sys.executable, "-c", _SIGTERM_SCRIPT], cwd=root, capture_output=True, text=True, timeout=60)
    assert "StopRequested" not in proc.stdout
    assert proc.returncode == -signal.SIGTERM, (proc.returncode, proc.stdout, proc.stderr[-2000:])

