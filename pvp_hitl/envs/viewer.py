"""``render_mode="human"``: the task's RGB frame shown in a window (pygame, opened on first use)."""

from __future__ import annotations

from typing import Any

import numpy as np

RENDER_MODES = ("human", "rgb_array")


def check_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` itself if it is None or one of :data:`RENDER_MODES`, else a ValueError naming it."""
    if render_mode not in (None, *RENDER_MODES):
        raise ValueError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
    return render_mode


def task_render_mode(render_mode: str | None) -> str | None:
    """What the task is built with: it draws RGB frames for both modes."""
    return None if check_render_mode(render_mode) is None else "rgb_array"


def present(frame: np.ndarray | None, window: FrameWindow | None) -> np.ndarray | None:
    """``render()`` of an env: the frame itself ("rgb_array"), or None after showing it in ``window`` ("human")."""
    if window is None:
        return frame
    window.show(frame)
    return None


class FrameWindow:
    """A window that shows RGB frames, scaled to at least ``min_width`` pixels wide."""

    def __init__(self, title: str = "pvp-hitl", min_width: int = 480) -> None:
        self.title, self.min_width = title, min_width
        self._screen: Any = None
        self._pygame: Any = None

    def show(self, frame: np.ndarray | None) -> None:
        if frame is None:
            return
        if self._pygame is None:
            import pygame  # only a human viewer needs it

            pygame.init()
            self._pygame = pygame
        pygame = self._pygame
        h, w = frame.shape[:2]
        scale = max(1, self.min_width // max(w, 1))
        size = (w * scale, h * scale)
        if self._screen is None or self._screen.get_size() != size:
            self._screen = pygame.display.set_mode(size)
            pygame.display.set_caption(self.title)
        surface = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
        self._screen.blit(pygame.transform.scale(surface, size), (0, 0))
        pygame.event.pump()
        pygame.display.flip()

    def close(self) -> None:
        if self._pygame is not None and self._pygame.display.get_init():
            self._pygame.display.quit()
        self._screen = None
