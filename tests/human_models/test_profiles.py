"""Device profiles applied to a continuous expert action."""

import numpy as np
import pytest

from human_models import make_profile


def _run(name, actions, seed=0):
    profile = make_profile(name)
    profile.reset()
    rng = np.random.default_rng(seed)
    return np.array([profile(np.asarray(a, dtype=np.float32), rng) for a in actions])


def test_keyboard_is_quantised_and_incremental():
    out = _run("keyboard", [[0.9, -0.9]] * 5)
    assert np.allclose(out[0], [0.25, -0.25])  # one increment per step
    assert np.allclose(out[-1], [1.0, -1.0])
    assert np.allclose(out / 0.25, np.round(out / 0.25))


def test_gamepad_saturates_to_the_extremes():
    out = _run("gamepad", [[0.6, -0.02], [0.3, 0.8]])
    assert np.allclose(out, [[1.0, 0.0], [0.6, 1.0]])


def test_wheel_is_smooth_with_low_noise():
    target = np.zeros((200, 2))
    target[100:] = 1.0
    out = _run("wheel", target)
    assert np.std(out[:100]) < 0.05
    assert 0.4 < out[100, 0] < 0.6  # halfway after one step of the moving average
    assert abs(out[-1, 0] - 1.0) < 0.1


def test_unknown_profile_lists_the_known_ones():
    with pytest.raises(ValueError, match="gamepad, keyboard, wheel"):
        make_profile("mouse")
