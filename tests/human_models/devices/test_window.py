"""The device window (:mod:`human_models.devices.window`): the HUD's line wrapping and the task's frame scaled into
the frame area (headless: SDL's dummy driver)."""

from __future__ import annotations

import numpy as np
import pytest

from human_models.devices.window import FRAME_H, FRAME_W, DeviceWindow, wrap
from tests.human_models.devices.headless import pygame


class _Font:
    """Ten pixels a character."""

    def size(self, text: str) -> tuple[int, int]:
        return 10 * len(text), 20


def test_wrap_packs_the_parts_between_wide_gaps_and_breaks_a_long_part_at_spaces():
    font = _Font()
    assert wrap(font, "ab   cd   ef", 120) == ["ab   cd   ef"]  # 12 characters: one line
    assert wrap(font, "ab   cd   ef", 70) == ["ab   cd", "ef"]  # a part moves down whole
    assert wrap(font, "one two three four", 90) == ["one two", "three", "four"]
    assert wrap(font, "   ", 50) == []
    assert all(font.size(line)[0] <= 90 for line in wrap(font, "aa bb cc   dd ee ff gg", 90))


@pytest.fixture
def window():
    pygame.display.init()
    made = DeviceWindow("keyboard")
    yield made
    made.close()


@pytest.mark.parametrize(("shape", "size"), [((64, 64, 3), (FRAME_H, FRAME_H)), ((50, 200, 4), (FRAME_W, 180))],
                         ids=["square", "wide rgba"])
def test_a_frame_is_scaled_to_fit_the_frame_area_keeping_its_aspect_and_centred(window, shape, size):
    window.set_frame(np.zeros(shape, dtype=np.uint8))
    assert window.frame_size == (shape[1], shape[0])
    x, y, w, h = window.rect
    assert (w, h) == size and (x, y) == ((FRAME_W - w) // 2, (FRAME_H - h) // 2)
    assert window.frame.get_size() == size


@pytest.mark.parametrize("frame", [None, np.zeros((8, 8)), np.zeros((8, 8, 2))], ids=["none", "grey", "2 channels"])
def test_anything_but_an_rgb_array_leaves_the_placeholder(window, frame):
    window.set_frame(np.zeros((8, 8, 3), dtype=np.uint8))
    window.set_frame(frame)
    assert window.frame is None
