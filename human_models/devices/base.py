"""The part every device shares: the pygame window and HUD, pause, emergency stop, the two act modes.

pygame is imported here (and by the device modules) only; see :mod:`human_models.devices` for the
key map.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np

from human_models.devices.display import check_display, pygame, restore_default_sigterm
from human_models.protocol import Decision, HumanBase, StopRequested

APPROVE, PAUSE, STOP = "approve", "pause", "stop"
Command = int | str  # an action index (a discrete take-over), APPROVE, PAUSE or STOP

PAUSE_KEYS = frozenset({pygame.K_F1, pygame.K_PAUSE})

_POLL_HZ = 60
_FRAME_W, _FRAME_H, _LINE_H, _HUD_LINES = 720, 420, 22, 4


class DeviceHuman(HumanBase):
    """The window, HUD, pause and stop shared by the devices; subclasses read their input.

    Raises RuntimeError at construction when pygame has no real display (its dummy or offscreen
    driver), unless ``allow_headless=True`` (tests, scripted input).
    """

    kind = "device"

    def __init__(self, task: Any = None, *, fps: float | None = 10.0, steering_index: int = 0,
                 allow_headless: bool = False) -> None:
        check_display(self.kind, allow_headless)
        self.allow_headless = bool(allow_headless)
        if fps is not None and not fps > 0:
            raise ValueError(f"fps must be > 0 or None, got {fps!r}")
        if steering_index not in (0, 1):
            raise ValueError(f"steering_index must be 0 or 1, got {steering_index!r}")
        self.fps = fps
        self.steering_index = steering_index
        self.task: Any = None
        self._discrete = True
        self._screen: Any = None
        self._font: Any = None
        self._clock: Any = None
        self._frame: Any = None
        self._paused = False
        self._novice_action: Any = None
        self._state_line = ""
        self._current = np.zeros(2)  # continuous: the device's action in [-1, 1]^2 (steering, throttle)
        self._intervening = False
        self.episode, self.steps, self.takeovers = 0, 0, 0
        self._ep_steps, self._ep_takeovers = 0, 0
        if task is not None:
            self.bind(task)

    # -- the Human protocol ---------------------------------------------------------------------
    def bind(self, task: Any) -> None:
        """Attach to ``task`` (discrete or continuous key map) and open the window. Idempotent."""
        space = task.action_space
        if isinstance(space, gym.spaces.Discrete):
            self._discrete = True
        elif isinstance(space, gym.spaces.Box) and space.shape == (2,) and space.is_bounded():
            self._discrete = False
        else:
            raise ValueError(f"{self.kind} human: unsupported action space {space} (need Discrete or a "
                             "bounded Box of shape (2,) = [steering, acceleration])")
        self.task = task
        self._start()

    def reset(self, *, seed: int | None = None) -> None:
        """Start an episode (``seed`` is ignored: a person has no random stream to re-seed)."""
        self.episode += 1
        self._ep_steps = self._ep_takeovers = 0
        self._current = np.zeros(2)
        self._intervening = False

    def act(self, observation: Any, novice_action: Any, state: Any) -> Decision:
        """Ask the person: blocks for discrete tasks, returns at once (paced to ``fps``) otherwise."""
        if self.task is None:
            raise RuntimeError(f"{self.kind} human: call bind(task) first (make_novice_env does it)")
        self._start()
        self._novice_action = novice_action
        self._state_line = self.task.hud(state)
        self._grab_frame()
        decision = self._act_discrete(novice_action) if self._discrete else self._act_continuous()
        self._intervening = decision.intervene
        self.steps += 1
        self._ep_steps += 1
        self.takeovers += decision.intervene
        self._ep_takeovers += decision.intervene
        return decision

    def close(self) -> None:
        """Close the window."""
        if pygame.display.get_init():
            pygame.display.quit()
        self._screen = self._font = None

    @property
    def takeover_rate(self) -> float:
        """Fraction of the steps so far (all episodes) with ``intervene=True``; 0 before any step."""
        return self.takeovers / self.steps if self.steps else 0.0

    @property
    def frame_available(self) -> bool:
        """Whether the last ``task.render()`` gave an RGB frame (else the window shows a placeholder)."""
        return self._frame is not None

    # -- the two modes --------------------------------------------------------------------------
    def _act_discrete(self, novice_action: Any) -> Decision:
        n = self.task.action_space.n
        while True:  # blocks until the person answers; polls at ~60 Hz
            self._draw()
            choice = self._handle()
            if choice == APPROVE:
                return Decision(False, int(novice_action))
            if isinstance(choice, int) and 0 <= choice < n:
                return Decision(True, choice)
            self._clock.tick(_POLL_HZ)

    def _act_continuous(self) -> Decision:
        self._handle()
        self._current = np.clip(self._continuous_action(), -1.0, 1.0)
        self._intervening = self._taking_over()
        self._draw()
        if self.fps is not None:
            self._clock.tick(self.fps)
        return Decision(self._intervening, self._to_space(self._current))

    def _to_space(self, value: np.ndarray) -> np.ndarray:
        """Map (steering, throttle) in [-1, 1]^2 to the task's Box."""
        space = self.task.action_space
        ordered = value if self.steering_index == 0 else value[::-1]
        out = space.low + (ordered + 1.0) / 2.0 * (space.high - space.low)
        return np.clip(out, space.low, space.high).astype(space.dtype)

    # -- input ----------------------------------------------------------------------------------
    def _commands(self) -> Iterator[Command]:
        """Commands from the pending events (one event at a time), then from polling the device."""
        while (event := pygame.event.poll()).type != pygame.NOEVENT:
            if event.type == pygame.QUIT:
                yield STOP
            elif event.type == pygame.KEYDOWN and getattr(event, "key", None) == pygame.K_ESCAPE:
                yield STOP
            elif event.type == pygame.KEYDOWN and getattr(event, "key", None) in self._pause_keys():
                yield PAUSE
            else:
                command = self._on_event(event)
                if command is not None:
                    yield command
        yield from self._poll_device()

    def _handle(self) -> Command | None:
        """Process the pending input (pausing if asked); return the first discrete choice, if any."""
        for command in self._commands():
            if command == STOP:
                raise StopRequested(f"{self.kind} human pressed Esc (emergency stop)")
            if command == PAUSE:
                self._pause()
            elif self._discrete:
                return command
        return None

    def _pause(self) -> None:
        """Block until the pause key is pressed again; Esc still raises StopRequested."""
        self._paused = True
        try:
            while True:
                self._draw()
                for command in self._commands():
                    if command == STOP:
                        raise StopRequested(f"{self.kind} human pressed Esc (emergency stop) while paused")
                    if command == PAUSE:
                        return
                self._clock.tick(_POLL_HZ)
        finally:
            self._paused = False

    def _pause_keys(self) -> frozenset[int]:
        return PAUSE_KEYS

    def _on_event(self, event: Any) -> Command | None:
        """A subclass hook: handle one pygame event, maybe returning a command."""
        return None

    def _poll_device(self) -> list[Command]:
        """A subclass hook: commands from polling the device's state."""
        return []

    def _continuous_action(self) -> np.ndarray:
        raise NotImplementedError

    def _taking_over(self) -> bool:
        raise NotImplementedError

    # -- window ---------------------------------------------------------------------------------
    def _start(self) -> None:
        """Open the window, or reopen it if something (e.g. a simulator's viewer) shut pygame down."""
        if self._screen is not None and pygame.display.get_init() and pygame.font.get_init():
            if pygame.display.get_surface() is not None:
                return
        try:
            pygame.display.init()
            pygame.font.init()
            self._screen = pygame.display.set_mode((_FRAME_W, _FRAME_H + _LINE_H * _HUD_LINES + 10))
            restore_default_sigterm()
        except pygame.error as err:
            raise RuntimeError(
                f"{self.kind} human: cannot open a pygame window ({err}); a real human needs a display "
                "(for headless tests set SDL_VIDEODRIVER=dummy and pass allow_headless=True)"
            ) from err
        self._font = pygame.font.Font(None, 22)
        self._clock = pygame.time.Clock()
        self._set_caption()

    def _set_caption(self) -> None:
        title = f"pvp-hitl: {self.kind} human - {getattr(self.task, 'id', 'task')}"
        if pygame.display.get_caption()[:1] != (title,):
            pygame.display.set_caption(title)

    def _grab_frame(self) -> None:
        try:
            frame = self.task.render()
        except Exception:  # a task without rgb rendering may raise instead of returning None
            frame = None
        self._set_caption()  # a simulator's own viewer may rename the window
        if not (isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] >= 3):
            self._frame = None
            return
        rgb = np.ascontiguousarray(frame[:, :, :3].swapaxes(0, 1), dtype=np.uint8)
        surface = pygame.surfarray.make_surface(rgb)
        scale = min(_FRAME_W / surface.get_width(), _FRAME_H / surface.get_height())
        size = (max(1, int(surface.get_width() * scale)), max(1, int(surface.get_height() * scale)))
        self._frame = pygame.transform.scale(surface, size)

    def _draw(self) -> None:
        screen, font = self._screen, self._font
        screen.fill((20, 20, 20))
        if self._frame is not None:
            w, h = self._frame.get_size()
            screen.blit(self._frame, ((_FRAME_W - w) // 2, (_FRAME_H - h) // 2))
        else:
            pygame.draw.rect(screen, (60, 60, 60), (20, 20, _FRAME_W - 40, _FRAME_H - 40))
            text = font.render("no frame: make the task with render_mode='rgb_array'", True, (230, 230, 230))
            screen.blit(text, text.get_rect(center=(_FRAME_W // 2, _FRAME_H // 2)))
        for i, line in enumerate(self._hud_lines()):
            highlight = i == 1 and (self._paused or (self._intervening and not self._discrete))
            color = (255, 200, 60) if highlight else (230, 230, 230)
            screen.blit(font.render(line, True, color), (10, _FRAME_H + 5 + i * _LINE_H))
        pygame.display.flip()

    def _hud_lines(self) -> list[str]:
        ep_rate = self._ep_takeovers / self._ep_steps if self._ep_steps else 0.0
        lines = [f"episode {self.episode}: {self._ep_steps} steps, takeover rate {ep_rate:.0%}   "
                 f"all: {self.steps} steps, takeover rate {self.takeover_rate:.0%}   {self._state_line}"]
        if self._paused:
            lines.append(f"PAUSED - press {'F1/Pause' if self._discrete else 'P/F1'} to resume, Esc to stop")
        elif self._discrete:
            a = None if self._novice_action is None else int(self._novice_action)
            names = tuple(getattr(self.task, "action_names", ()))  # Task.action_names: () = unnamed
            proposal = "-" if a is None else f"{names[a]} ({a})" if 0 <= a < len(names) else str(a)
            lines.append(f"novice proposes: {proposal}   - waiting for you")
        else:
            novice = np.asarray([] if self._novice_action is None else self._novice_action, dtype=float)
            novice_text = " ".join(f"{v:+.2f}" for v in novice.ravel()) or "-"
            mode = "YOU DRIVE" if self._intervening else "novice drives"
            lines.append(f"{mode}   you: steer {self._current[0]:+.2f} throttle {self._current[1]:+.2f}"
                         f"   novice: [{novice_text}]")
        lines.append(self._help())
        if self._frame is None:
            lines.append("(no rgb rendering: the task was not made with render_mode='rgb_array')")
        return lines

    def _help(self) -> str:
        return "Esc stop  F1/Pause pause"


