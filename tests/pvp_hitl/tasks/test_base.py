"""The Task contract (pvp_hitl.tasks.base): action checks naming what is wrong, stepping after the end, options
checked against the constructor's keywords, and the defaults of the optional hooks."""

import gymnasium as gym
import numpy as np
import pytest

from pvp_hitl.tasks.base import EpisodeOver, Task, keyword_names, unknown_options


class Toy(Task):
    """Two steps an episode; the action space is set per instance."""

    id = "toy"
    discrete = False

    def __init__(self, space: gym.Space, size: int = 3, render_mode: str | None = None) -> None:
        super().__init__(render_mode)
        self.action_space, self.t = space, 0

    def state(self):
        return self.t

    def _reset(self, seed):
        self.t = 0
        return 0, {}

    def _step(self, action):
        self.t += 1
        return self.t, 1.0, False, self.t >= 2, {"cost": 0.0, "success": False, "route_completion": 0.0}


BOX = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def test_a_discrete_action_is_an_int_in_range_and_anything_else_is_named():
    task = Toy(gym.spaces.Discrete(3))
    assert task.check_action(np.int64(2)) == 2 and type(task.check_action(np.array(1))) is int
    for bad, says in [(3, "action 3 is outside Discrete(3)"), (-1, "action -1 is outside Discrete(3)"),
                      (True, "action True is not an integer"), (1.0, "action 1.0 is not an integer"),
                      (np.array([1]), "action has shape (1,), expected a scalar")]:
        with pytest.raises(ValueError, match=f"task 'toy': {says}".replace("(", r"\(").replace(")", r"\)")):
            task.check_action(bad)


def test_a_continuous_action_is_float32_of_the_spaces_shape_within_its_bounds():
    task = Toy(BOX)
    out = task.check_action([0.5, -1.0])
    assert out.dtype == np.float32 and out.tolist() == [0.5, -1.0]
    with pytest.raises(ValueError, match=r"action has shape \(3,\), expected \(2,\)"):
        task.check_action([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"action \[nan, 0.0\] is not finite"):
        task.check_action([np.nan, 0.0])
    with pytest.raises(ValueError, match=r"action \[1.5, 0.0\] is outside the space \[\[-1.0, -1.0\], \[1.0, 1.0\]\]"):
        task.check_action([1.5, 0.0])


def test_an_unbounded_space_checks_finiteness_the_slow_way():
    task = Toy(gym.spaces.Box(-np.inf, np.inf, (2,), np.float32))
    assert task.check_action([1e30, -2.0]).tolist() == [np.float32(1e30), -2.0]
    with pytest.raises(ValueError, match="is not finite"):
        task.check_action([np.inf, 0.0])


def test_stepping_after_the_episode_ended_is_episode_over_until_reset():
    task = Toy(BOX)
    with pytest.raises(EpisodeOver, match="call reset"):  # never reset
        task.step([0.0, 0.0])
    task.reset(seed=0)
    assert not task.episode_over
    task.step([0.0, 0.0])
    *_, truncated, _ = task.step([0.0, 0.0])
    assert truncated and task.episode_over
    with pytest.raises(EpisodeOver, match="task 'toy': step\\(\\) called after the episode ended"):
        task.step([0.0, 0.0])
    task.reset()
    assert task.step([0.0, 0.0])[0] == 1


def test_options_are_checked_against_the_constructors_keywords():
    assert keyword_names(Toy.__init__) == ({"space", "size"}, False)
    assert Toy.check_options({"size": 4}) is None
    with pytest.raises(ValueError, match=r"task 'toy' takes no option 'colour' \(task_options.colour\); its "
                                         r"options: size, space"):
        Toy.check_options({"colour": 1, "size": 4})

    class Open(Toy):
        def __init__(self, space, **kwargs):
            super().__init__(space)

    assert keyword_names(Open.__init__) == ({"space"}, True)
    assert Open.check_options({"anything": 1}) is None  # a **kwargs constructor takes any option
    with pytest.raises(ValueError, match="its options: none"):
        unknown_options("bare", {"x": 1}, set())


def test_render_mode_is_none_or_rgb_array_and_the_hooks_have_quiet_defaults():
    with pytest.raises(ValueError, match="task 'toy': render_mode must be None or 'rgb_array', got 'human'"):
        Toy(BOX, render_mode="human")
    task = Toy(BOX, render_mode="rgb_array")
    assert (task.render(), task.render_fps, task.hud(0), task.screen_pose(0), task.close()) == (None, 10, "", None,
                                                                                                  None)
