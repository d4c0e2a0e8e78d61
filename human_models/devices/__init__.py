"""Real humans at a keyboard or a gamepad: pygame devices implementing the ``Human`` protocol.

``make_device_human("keyboard" | "gamepad", task)`` — what ``make_novice_env(..., human="keyboard")``
calls — returns a :class:`KeyboardHuman` or a :class:`GamepadHuman`. A device opens its pygame
window when it is bound to a task (the constructor's ``task``, or ``bind``, which the novice env
calls). The window shows the task's frame (``task.render()``: make the task with
``render_mode="rgb_array"``; otherwise a placeholder is drawn and the HUD says so), what the novice
proposes, and a HUD: episode, steps, takeover rate so far (fraction of steps with
``intervene=True``, this episode and overall) and whether the session is paused. Call ``close()``
when done.

Key map (the window must have the keyboard focus)
-------------------------------------------------

Always::

    Esc            emergency stop: act() raises human_models.StopRequested (the training loop ends
                   cleanly and keeps what was logged). Closing the window does the same.
    F1 / Pause     pause: act() blocks until pressed again (Esc still stops while paused).

Discrete tasks (MiniGrid). act() BLOCKS, polling input at ~60 Hz, until you press an approve key or
an action key: pressing nothing never intervenes by itself, the episode simply waits for you::

    Enter / A      approve the novice's proposed action: intervene=False, a_h = a_n
    Left / Right   take over: turn left (0) / turn right (1)
    Up             take over: forward (2)
    P              take over: pickup (3)
    D              take over: drop (4)
    T / Space      take over: toggle (5)
                   (done (6) has no key: it never helps in these tasks)

Continuous tasks (highway: action [steering, acceleration] in [-1, 1]). act() does NOT block: it
handles the pending events and returns, pacing the loop to ``fps`` steps per second (default 10, the
highway task's control rate; ``fps=None`` = as fast as the env steps). Keyboard values ramp: while a
key is held its axis moves toward ±1 by ``increment`` (0.25) per step, and back toward 0 once
released (like the simulated ``keyboard`` profile)::

    Left/A, Right/D    steer left (-) / right (+)      (highway-env: positive steering = right)
    Up/W, Down/S       accelerate (+) / brake (-)
    Space / Shift      HOLD to take over: intervene=True with the keyboard's action. Not held:
                       intervene=False, and a_h is still the keyboard's current action.
    P                  pause (as F1 / Pause)

Gamepad (SDL joystick numbering, Xbox layout; every index is a constructor argument)::

    continuous   left stick x (axis 0) = steering, left stick y (axis 1, pushed up = +) = throttle,
                 dead zone 0.1; HOLD A (button 0) or RB (button 5) to take over
    discrete     D-pad or left stick left / right / up = turn left / turn right / forward;
                 A (0) approve, Y (3) pickup, B (1) drop, X (2) toggle; blocks like the keyboard
    both         Start (7) pauses; Esc and F1 / Pause on the keyboard work as above

Joystick input is read even when the window is not focused (``SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS``).
One device window per process. pygame is imported by this package only; nothing else in the library
needs it or a display. Without a real display (pygame falls back to its ``dummy`` or ``offscreen``
driver) a device raises RuntimeError at construction: nobody could answer it. For headless use
(tests, scripted input) set ``SDL_VIDEODRIVER=dummy`` and pass ``allow_headless=True``.

Signals are not the human: the devices set ``SDL_NO_SIGNAL_HANDLERS=1`` so that SDL does not turn a
SIGTERM into the QUIT event of a closed window (which raises StopRequested and is recorded as
``stopped_by_human``); a SIGTERM ends the process as it would without a device.
"""

from __future__ import annotations

from typing import Any

from human_models.devices.base import APPROVE, PAUSE, STOP, DeviceHuman
from human_models.devices.gamepad import GAMEPAD_DISCRETE, GamepadHuman
from human_models.devices.keyboard import KeyboardHuman


def make_device_human(kind: str, task: Any, **options: Any) -> KeyboardHuman | GamepadHuman:
    """A real human for ``task``: ``kind`` is "keyboard" or "gamepad"; ``options`` go to its class."""
    if kind == "keyboard":
        return KeyboardHuman(task, **options)
    if kind == "gamepad":
        return GamepadHuman(task, **options)
    raise ValueError(f"unknown device {kind!r}; use 'keyboard' or 'gamepad'")


__all__ = ["APPROVE", "GAMEPAD_DISCRETE", "PAUSE", "STOP", "DeviceHuman", "GamepadHuman", "KeyboardHuman",
           "make_device_human"]
