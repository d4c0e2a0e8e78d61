"""The device's pygame window: opened and verified, the task's frame with overlays, a HUD that fits, frame times.

pygame is imported by this package only (:mod:`human_models.devices.display`).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from human_models.devices import x11
from human_models.devices.display import HEADLESS_DRIVERS, pygame, restore_default_sigterm

FRAME_W, FRAME_H, LINE_H, HUD_LINES = 720, 420, 20, 6
WIDTH, HEIGHT = FRAME_W, FRAME_H + LINE_H * HUD_LINES + 8
VERIFY_SECONDS = 5.0  # how long a new window may take to be mapped and send its first event
_SHOWN_EVENTS = ("WINDOWSHOWN", "WINDOWEXPOSED", "VIDEOEXPOSE", "WINDOWFOCUSGAINED", "ACTIVEEVENT")
TEXT, HIGHLIGHT, NOVICE, PERSON = (230, 230, 230), (255, 200, 60), (80, 220, 255), (255, 200, 60)

Overlay = Callable[[Any, tuple[int, int, int, int]], None]  # draws on the screen inside the frame's rect


def wrap(font: Any, text: str, width: int) -> list[str]:
    """``text`` broken at its ``"  "`` gaps (else at spaces) into lines narrower than ``width`` pixels."""
    lines: list[str] = []
    for part in text.split("   "):
        part = part.strip()
        if not part:
            continue
        joined = f"{lines[-1]}   {part}" if lines else part
        if lines and font.size(joined)[0] <= width:
            lines[-1] = joined
            continue
        words, line = part.split(" "), ""
        for word in words:
            candidate = f"{line} {word}" if line else word
            if line and font.size(candidate)[0] > width:
                lines.append(line)
                line = word
            else:
                line = candidate
        lines.append(line)
    return lines


def arrow(screen: Any, color: tuple[int, int, int], start: tuple[float, float], angle: float, length: float,
          width: int = 4) -> None:
    """An arrow from ``start`` along ``angle`` (radians, screen coordinates: y down)."""
    end = (start[0] + length * math.cos(angle), start[1] + length * math.sin(angle))
    pygame.draw.line(screen, color, start, end, width)
    head = max(6.0, length * 0.35)
    for side in (2.6, -2.6):
        tip = (end[0] + head * math.cos(angle + side), end[1] + head * math.sin(angle + side))
        pygame.draw.line(screen, color, end, tip, width)


class DeviceWindow:
    """One pygame window per process: :meth:`open` (and verify), :meth:`set_frame`, :meth:`draw`, :meth:`close`.

    ``frame_times`` keeps the times (``time.perf_counter``) of the last draws, for measuring the frame rate.
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.screen: Any = None
        self.font: Any = None
        self.big: Any = None
        self.clock: Any = None
        self.frame: Any = None
        self.rect = (0, 0, FRAME_W, FRAME_H)  # where the frame is drawn: (x, y, w, h)
        self.frame_size = (0, 0)  # the task's frame size, before scaling
        self.frame_times: deque[float] = deque(maxlen=4096)
        self.watched = False  # the X11 connection is watched (:mod:`x11`)

    @property
    def is_open(self) -> bool:
        return self.screen is not None and pygame.display.get_init() and pygame.display.get_surface() is not None

    def open(self, title: str, *, verify: bool) -> None:
        """Open the window, or reopen it if something (e.g. a simulator's viewer) shut pygame down; with
        ``verify``, wait until the display server has mapped it and sent its first event (RuntimeError if not)."""
        if self.is_open and self.font is not None and pygame.font.get_init():
            return
        try:
            pygame.display.init()
            pygame.font.init()
            surface = pygame.display.get_surface()  # one window per process: a second device shares it
            shared = surface is not None and surface.get_size() == (WIDTH, HEIGHT)
            self.screen = surface if shared else pygame.display.set_mode((WIDTH, HEIGHT))
            verify = verify and not shared  # verified when it was opened
            restore_default_sigterm()
        except pygame.error as err:
            raise RuntimeError(f"{self.kind} human: cannot open a pygame window ({err}); a real human needs a "
                               "display (DISPLAY or WAYLAND_DISPLAY; Xvfb for scripted key events)") from err
        self.font, self.big = pygame.font.Font(None, 22), pygame.font.Font(None, 64)
        self.clock = pygame.time.Clock()
        self.caption(title)
        driver = pygame.display.get_driver()
        # pygame's get_wm_info() crashed (segfault) on a display reopened in the same process: once only
        self.watched = driver == "x11" and x11.first_window() and x11.watch(pygame.display.get_wm_info())
        if verify and driver not in HEADLESS_DRIVERS:
            self._verify(driver)

    def _verify(self, driver: str) -> None:
        """The window is there: the server mapped it and its first event arrived (else one RuntimeError line)."""
        kinds = [getattr(pygame, name) for name in _SHOWN_EVENTS if hasattr(pygame, name)]
        deadline = time.monotonic() + VERIFY_SECONDS
        while time.monotonic() < deadline:
            pygame.event.pump()
            if x11.lost():
                break
            if pygame.event.peek(kinds) and pygame.display.get_active():
                return
            time.sleep(0.02)
        self.close()
        why = f"the display connection was lost ({x11.lost()})" if x11.lost() else \
            f"no map or expose event within {VERIFY_SECONDS:.0f} s"
        raise RuntimeError(f"{self.kind} human: the window did not appear on the display (video driver {driver!r}: "
                           f"{why}); check that the display server runs and accepts windows")

    def caption(self, title: str) -> None:
        if pygame.display.get_caption()[:1] != (title,):
            pygame.display.set_caption(title)

    def set_frame(self, frame: Any) -> None:
        """Scale an RGB array (H, W, 3+) into the frame area; anything else leaves a placeholder."""
        if not (isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] >= 3):
            self.frame = None
            return
        rgb = np.ascontiguousarray(frame[:, :, :3].swapaxes(0, 1), dtype=np.uint8)
        surface = pygame.surfarray.make_surface(rgb)
        self.frame_size = surface.get_size()
        scale = min(FRAME_W / surface.get_width(), FRAME_H / surface.get_height())
        size = (max(1, int(surface.get_width() * scale)), max(1, int(surface.get_height() * scale)))
        self.frame = pygame.transform.scale(surface, size)
        self.rect = ((FRAME_W - size[0]) // 2, (FRAME_H - size[1]) // 2, *size)

    def draw(self, hud: Sequence[tuple[str, bool]], *, banner: str | None = None,
             overlay: Overlay | None = None) -> None:
        """The frame (or a placeholder), ``overlay`` on it, a centred ``banner``, and the HUD lines (text,
        highlighted), each wrapped to the window's width; then flip."""
        screen, font = self.screen, self.font
        screen.fill((20, 20, 20))
        if self.frame is not None:
            screen.blit(self.frame, self.rect[:2])
            if overlay is not None:
                overlay(screen, self.rect)
        else:
            pygame.draw.rect(screen, (60, 60, 60), (20, 20, FRAME_W - 40, FRAME_H - 40))
            text = font.render("no frame: make the task with render_mode='rgb_array'", True, TEXT)
            screen.blit(text, text.get_rect(center=(FRAME_W // 2, FRAME_H // 2)))
        if banner:
            text = self.big.render(banner, True, HIGHLIGHT)
            box = text.get_rect(center=(FRAME_W // 2, FRAME_H // 2)).inflate(30, 16)
            pygame.draw.rect(screen, (0, 0, 0), box)
            screen.blit(text, text.get_rect(center=box.center))
        rows = [(line, lit) for text, lit in hud for line in wrap(font, text, FRAME_W - 16)][:HUD_LINES]
        for i, (line, lit) in enumerate(rows):
            screen.blit(font.render(line, True, HIGHLIGHT if lit else TEXT), (8, FRAME_H + 4 + i * LINE_H))
        pygame.display.flip()
        self.frame_times.append(time.perf_counter())

    def screenshot(self, path: str) -> None:
        """Save what the window shows now (PNG)."""
        pygame.image.save(self.screen, path)

    def close(self) -> None:
        if pygame.display.get_init() and x11.lost() is None:  # a lost one cannot be closed (:mod:`x11`)
            pygame.display.quit()
        self.screen = self.font = self.big = None


__all__ = ["HEIGHT", "WIDTH", "DeviceWindow", "arrow", "wrap"]
