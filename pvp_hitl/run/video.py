"""The MP4 of ``pvp-hitl eval --video``: each frame cropped to the scene, a small episode/step overlay, the
steps the human controlled framed red, and a check that the frames are not blank.

A renderer clears its canvas to black; where most of a frame is black, the scene is the rest: MiniGrid
renders its whole grid, most of it black outside the rooms (a frame whose most common colour is not
black, as highway's road, is the scene whole). Each episode's box is found on its first frame (the rooms
move from seed to seed) and every frame of the episode is cut to it, then fitted, aspect kept, into the
video's size: the first episode's box (a video has one size), at least :data:`MIN_SIDE` pixels on its
longer side, both sides even (H.264's yuv420p).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

BORDER = 6  # pixels of the takeover frame
MIN_SIDE = 320  # the video's longer side at least, in pixels
MARGIN = 4  # pixels of background kept around the scene


def mark_takeover(frame: np.ndarray) -> np.ndarray:
    """``frame`` with a red border (a step the human controlled)."""
    out = frame.copy()
    out[:BORDER], out[-BORDER:], out[:, :BORDER], out[:, -BORDER:] = (255, 0, 0), (255, 0, 0), (255, 0, 0), (255, 0, 0)
    return out


def background(frame: np.ndarray) -> np.ndarray:
    """The frame's most common colour (every 4th pixel each way counted): what is not the scene."""
    colours, counts = np.unique(frame[::4, ::4].reshape(-1, frame.shape[-1]), axis=0, return_counts=True)
    return colours[np.argmax(counts)]


def scene_box(frame: np.ndarray) -> tuple[int, int, int, int]:
    """``(top, bottom, left, right)`` of the 2x2 blocks of pixels that are all not black, on a frame whose
    :func:`background` is black (a 1-pixel line, as MiniGrid's grid over its empty canvas, is not scene),
    with :data:`MARGIN` pixels around; the whole frame otherwise, or when nothing is scene."""
    h, w = frame.shape[:2]
    if np.any(background(frame) != 0):  # not a black canvas: the frame is the scene
        return 0, h, 0, w
    d = np.any(frame != 0, axis=-1)
    drawn = d[:-1, :-1] & d[1:, :-1] & d[:-1, 1:] & d[1:, 1:]
    rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
    if rows.size == 0:
        return 0, h, 0, w
    return (int(max(rows[0] - MARGIN, 0)), int(min(rows[-1] + 2 + MARGIN, h)), int(max(cols[0] - MARGIN, 0)),
            int(min(cols[-1] + 2 + MARGIN, w)))


def _fit(frame: np.ndarray, size: tuple[int, int], fill: np.ndarray) -> np.ndarray:
    """``frame`` scaled, aspect kept, into a ``size`` (height, width) canvas of colour ``fill``."""
    from PIL import Image

    h, w = size
    scale = min(h / frame.shape[0], w / frame.shape[1])
    fh, fw = max(1, round(frame.shape[0] * scale)), max(1, round(frame.shape[1] * scale))
    scaled = np.asarray(Image.fromarray(frame).resize((fw, fh), Image.NEAREST)) if (fh, fw) != frame.shape[:2] \
        else frame
    out = np.empty((h, w, 3), np.uint8)
    out[:] = fill
    top, left = (h - fh) // 2, (w - fw) // 2
    out[top:top + fh, left:left + fw] = scaled
    return out


def overlay(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with ``text`` in small white letters on a dark strip at its bottom left."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    x, y = BORDER + 2, frame.shape[0] - BORDER - 14
    left, top, right, bottom = draw.textbbox((x, y), text)
    draw.rectangle((left - 2, top - 2, right + 2, bottom + 2), fill=(0, 0, 0))
    draw.text((x, y), text, fill=(255, 255, 255))
    return np.asarray(image)


class EpisodeVideo:
    """Frames in, an MP4 out (``imageio[ffmpeg]``): :meth:`add` per step, :meth:`close` at the end, then
    :meth:`check_drawn`, which raises when every frame was blank (one colour), naming the cause and the fix."""

    @staticmethod
    def check_installed() -> None:
        """RuntimeError naming the extra when ``imageio`` is missing (before any work)."""
        try:
            import imageio.v2  # noqa: F401
        except ImportError as err:
            raise RuntimeError("--video needs the video extra: pip install 'pvp-hitl[video]'") from err

    def __init__(self, path: str | Path, fps: int = 10) -> None:
        self.check_installed()
        import imageio.v2 as imageio

        self.path = str(path)
        self._writer: Any = imageio.get_writer(self.path, fps=fps, macro_block_size=1)
        self._size: tuple[int, int] | None = None
        self._box: tuple[int, int, int, int] | None = None
        self._fill = np.zeros(3, np.uint8)
        self.frames, self._drawn = 0, False

    def new_episode(self) -> None:
        """The next frame starts an episode: its scene box is found anew."""
        self._box = None

    def add(self, frame: np.ndarray, *, episode: int, step: int, takeover: bool) -> None:
        """Append one step's frame: cropped to the scene, fitted to the video's size, the overlay written,
        framed red when the human was in control."""
        frame = np.asarray(frame, np.uint8)[..., :3]
        self._drawn = self._drawn or bool(frame.min() != frame.max())
        if self._box is None:
            self._box, self._fill = scene_box(frame), background(frame)
        top, bottom, left, right = self._box
        scene = frame[top:bottom, left:right]
        if self._size is None:
            grow = max(1.0, MIN_SIDE / max(scene.shape[:2]))
            self._size = (2 * round(scene.shape[0] * grow / 2), 2 * round(scene.shape[1] * grow / 2))  # even: yuv420p
        out = overlay(_fit(scene, self._size, self._fill), f"episode {episode}  step {step}")
        self._writer.append_data(mark_takeover(out) if takeover else out)
        self.frames += 1

    def close(self) -> None:
        """Finish the file (again: nothing)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def check_drawn(self) -> None:
        """Raise when every frame was blank, after :meth:`close` (the file is kept)."""
        if self.frames and not self._drawn:
            raise RuntimeError(f"--video {self.path}: all {self.frames} frames are blank (one colour): the task's "
                               f"renderer drew nothing (SDL_VIDEODRIVER={os.environ.get('SDL_VIDEODRIVER', 'unset')}); "
                               "with no display set SDL_VIDEODRIVER=offscreen (the file was written, blank)")


__all__ = ["BORDER", "EpisodeVideo", "mark_takeover", "overlay", "scene_box"]
