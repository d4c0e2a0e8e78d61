"""Real humans at a keyboard or a gamepad: pygame devices implementing the ``Human`` protocol.

``make_device_human("keyboard" | "gamepad", task)`` — what ``make_novice_env(..., human="keyboard")``
calls — returns a :class:`KeyboardHuman` or a :class:`GamepadHuman`. A device opens its pygame
window when it is bound to a task (the constructor's ``task``, or ``bind``, which the novice env
calls) and checks that it is really there: the display server mapped it and sent its first event
within 5 s, else a RuntimeError (one line from the CLI, exit 2) before any step. The window shows the
task's frame (``task.render()``: make the task with ``render_mode="rgb_array"``; otherwise a
placeholder is drawn and the HUD says so), the novice's proposal drawn where the task puts the agent
(``Task.screen_pose``: a blue arrow on MiniGrid's grid; on the road a blue ghost of the novice's steering
and throttle, and the person's own in yellow while they drive), and a HUD wrapped to the 720-pixel
window: episode, steps, takeover rate (this episode and overall), the keys. Call ``close()`` when done.

Key map: one for every task (the window must have the keyboard focus)
---------------------------------------------------------------------

A key means one thing on every task, or nothing: pause and stop are on keys no task uses for an action.

    ==================  ===================================  ======================================
    key                 MiniGrid (discrete)                  highway (continuous)
    ==================  ===================================  ======================================
    Esc                 stop (checkpoint, summary, resume)   stop
    F1 / Pause          pause; again to resume               pause; again to resume
    F2                  pause at this episode's end          pause at this episode's end
    Enter               approve the novice (I = 0, a_h=a_n)  -
    Left / Right        take over: turn left (0) / right (1) steer left (-) / right (+)
    Up                  take over: forward (2)               accelerate (+)
    Down                -                                    brake (-)
    P / D / T           take over: pickup (3) / drop (4) /   -
                        toggle (5)
    Space / Shift       -                                    HOLD to take over
    ==================  ===================================  ======================================

(MiniGrid's done (6) has no key: it never helps in these tasks.) Closing the window stops as Esc does.

Discrete tasks: act() BLOCKS, polling input at ~60 Hz, until you press Enter or an action key:
pressing nothing never intervenes by itself, the episode simply waits for you.

Continuous tasks: act() does not block: it handles the pending events and returns, pacing the run
to ``fps`` steps per second (default 5, :data:`RATE`; ``pvp-hitl train --human-rate HZ``, config
``human.rate``; ``fps=None`` = as fast as the env steps). Highway's control step is 0.1 s of simulated
time, so 5 steps per second is half its real time: a person's reaction time (~0.25 s) is about one
step, and a held arrow reaches full steering in 4 steps (0.8 s: ``increment`` 0.25 per step, back
toward 0 once released). While Space or Shift is held: intervene=True with the keyboard's action;
not held: intervene=False, and a_h is still the keyboard's current action.

Pacing: each continuous episode starts after a "get ready" countdown (``countdown``, 2 s); every
episode's last frame stays up with how it ended (SUCCESS / CRASH / TIME UP; ``end_hold``, 1 s); F2
pauses there. While the novice learns between steps, the trainer calls :meth:`DeviceHuman.idle`
between its gradient steps and the window redraws at up to 30 Hz ("the novice is learning"); keys
pressed then wait in the queue for the next step. While the novice is evaluated in the training
process (``eval.workers = 0``, the default) the trainer calls ``idle(evaluating=True)`` before each
of the evaluation's actions: the window redraws the same way under an EVALUATING banner, and the keys
pressed then are read and dropped (none becomes the next step's answer), except Esc and the close
button, which stop the run at the next ``act`` once the evaluation is done and recorded, and F1,
which pauses there (:mod:`human_models.devices.pacing`).

Why 5 steps per second: the old default, 10, was highway's real time (0.1 s of simulation per step),
which left a person's reaction (~0.25 s) two to three steps behind the car and a held arrow only 0.4 s
to full steering; at 5 a reaction is about one step. It is a default for a person who is learning
the task; ``--human-rate 10`` drives in real time.

Gamepad (SDL joystick numbering, Xbox layout; every index is a constructor argument)::

    continuous   left stick x (axis 0) = steering, left stick y (axis 1, pushed up = +) = throttle,
                 dead zone 0.1; HOLD A (button 0) or RB (button 5) to take over
    discrete     D-pad or left stick left / right / up = turn left / turn right / forward;
                 A (0) approve, Y (3) pickup, B (1) drop, X (2) toggle; blocks like the keyboard
    both         Start (7) pauses; Esc, F1 / Pause and F2 on the keyboard work as above

Joystick input is read even when the window is not focused (``SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS``).
One device window per process. pygame is imported by this package only; nothing else in the library
needs it or a display. Without a real display (pygame falls back to its ``dummy`` or ``offscreen``
driver) a device raises RuntimeError at construction: nobody could answer it. For headless use
(tests posting pygame events) set ``SDL_VIDEODRIVER=dummy`` and pass ``allow_headless=True``; the
command line has no such flag, since nobody could press a key (scripted keys need a display: Xvfb).

How a person's run stops: every way raises ``StopRequested`` with ``stopped_by`` (``summary.json``):
Esc ``"human"``, the close button ``"window_closed"``, another client destroying the window
``"window_destroyed"``, the display connection ending (server gone, ``xdotool windowkill``)
``"display_lost"``. On X11 the last two would end the process inside Xlib (``exit(1)``);
:mod:`human_models.devices.x11` turns them into that flag instead. The trainer then writes a
checkpoint at the current step and the summary, as for Ctrl-C. Signals are not the human: the devices
set ``SDL_NO_SIGNAL_HANDLERS=1`` so that SDL does not turn a SIGTERM into the QUIT event of a closed
window; a signal stops the run as it does without a device.
"""

from __future__ import annotations

from typing import Any

from human_models.devices.base import APPROVE, PAUSE, RATE, STOP, DeviceHuman
from human_models.devices.gamepad import GAMEPAD_DISCRETE, GamepadHuman
from human_models.devices.keyboard import KeyboardHuman


def make_device_human(kind: str, task: Any, **options: Any) -> KeyboardHuman | GamepadHuman:
    """A real human for ``task``: ``kind`` is "keyboard" or "gamepad"; ``options`` go to its class."""
    if kind == "keyboard":
        return KeyboardHuman(task, **options)
    if kind == "gamepad":
        return GamepadHuman(task, **options)
    raise ValueError(f"unknown device {kind!r}; use 'keyboard' or 'gamepad'")


__all__ = ["APPROVE", "GAMEPAD_DISCRETE", "PAUSE", "RATE", "STOP", "DeviceHuman", "GamepadHuman", "KeyboardHuman",
           "make_device_human"]
