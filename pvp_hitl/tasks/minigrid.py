"""MiniGrid tasks with an exact shortest-path expert and violation oracle (docs/design.md, "Architecture", Tasks).

The novice sees the 7×7×3 egocentric semantic map (paper, appendix F) and has the seven MiniGrid
actions (left, right, forward, pickup, drop, toggle, done).

The planner solves the deterministic shortest-path problem over the full state
(cell, direction, which doors are open) by one backward breadth-first search per layout, over the
free cells only (≈40 cells × 4 directions × 2^doors states for the four-room task). Every step costs
1, so ``Q*(s, a) = −(1 + V(s'))`` with ``V`` the number of steps to the goal, and

    C(s, a) = 1  iff  1 + V(next(s, a)) > V(s)          (a is not an optimal action)

Actions that change nothing (pickup and drop with nothing to carry, done, walking into a wall) are
therefore always violations, so a violating action exists in every state. Locked doors are walls
(these tasks have none). The time limit is ignored by the planner. The layout's tables are cached
(LRU, keyed by the grid), so evaluating the oracle or the expert is a table lookup.

Seeds: training episodes draw layouts from ``range(0, 100_000)``; the 200 test layouts are
``range(100_000, 100_200)``.

``route_completion`` = 1 − V(s_T)/V(s_0): the fraction of the initial distance to the goal covered.
MiniGrid has no safety cost: ``cost`` is 0.
"""

from __future__ import annotations

from collections import OrderedDict, deque
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator
from minigrid.core.world_object import Door, Goal

from pvp_hitl.tasks.base import Task, keyword_names, unknown_options

#: MiniGrid's actions by index (what a device's HUD names a proposal by: ``Task.action_names``)
ACTION_NAMES = ("left", "right", "forward", "pickup", "drop", "toggle", "done")
LEFT, RIGHT, FORWARD, PICKUP, DROP, TOGGLE, DONE = range(len(ACTION_NAMES))
N_ACTIONS = len(ACTION_NAMES)
_DIR_VEC = ((1, 0), (0, 1), (-1, 0), (0, -1))
_INF = np.iinfo(np.int32).max
# Among several optimal actions the expert takes the first of this order.
_EXPERT_PREFERENCE = (FORWARD, TOGGLE, LEFT, RIGHT)


class Planner:
    """Exact cost-to-go over (cell, direction, door mask) for one layout.

    Attributes:
        value: steps to the goal for each state id (``_INF`` if unreachable).
        optimal: per state id, a bit mask over the 7 actions of the optimal ones.
        expert: per state id, the expert's (optimal) action.
    """

    def __init__(self, grid: Any, start: tuple[int, int]) -> None:
        self.cell_index: dict[tuple[int, int], int] = {}
        self.door_index: dict[tuple[int, int], int] = {}
        goal = None
        # Flood fill from the start over every cell the agent could ever stand on (doors count as
        # passable): the rest of the grid (walls, space outside the rooms) is never reached.
        seen, frontier = {start}, [start]
        while frontier:
            x, y = frontier.pop()
            obj = grid.get(x, y)
            if isinstance(obj, Goal):
                goal = (x, y)
                continue
            if isinstance(obj, Door):
                self.door_index[(x, y)] = len(self.door_index)
            self.cell_index[(x, y)] = len(self.cell_index)
            for dx, dy in _DIR_VEC:
                nx, ny = x + dx, y + dy
                if (nx, ny) in seen or not (0 <= nx < grid.width and 0 <= ny < grid.height):
                    continue
                nobj = grid.get(nx, ny)
                if nobj is None or isinstance(nobj, Goal) or nobj.can_overlap() or (
                    isinstance(nobj, Door) and not nobj.is_locked
                ):
                    seen.add((nx, ny))
                    frontier.append((nx, ny))
        if goal is None:
            raise ValueError("MiniGrid layout has no goal reachable from the start")
        n_cells, n_masks = len(self.cell_index), 1 << len(self.door_index)
        self.n_cells = n_cells
        n_states = n_masks * n_cells * 4
        terminal = n_states  # a virtual state: the goal has been reached
        cells = list(self.cell_index)
        # next_state[s, a] for the four actions that can change the state
        succ = np.empty((n_states, 4), dtype=np.int64)
        for mask in range(n_masks):
            for ci, (x, y) in enumerate(cells):
                for d in range(4):
                    s = (mask * n_cells + ci) * 4 + d
                    succ[s, 0] = s - d + (d - 1) % 4  # left
                    succ[s, 1] = s - d + (d + 1) % 4  # right
                    front = (x + _DIR_VEC[d][0], y + _DIR_VEC[d][1])
                    fwd = tog = s
                    if front == goal:
                        fwd = terminal
                    elif front in self.cell_index:
                        door = self.door_index.get(front)
                        if door is None or mask >> door & 1:
                            fwd = (mask * n_cells + self.cell_index[front]) * 4 + d
                        if door is not None:
                            tog = ((mask ^ (1 << door)) * n_cells + ci) * 4 + d
                    succ[s, 2], succ[s, 3] = fwd, tog
        value = np.full(n_states + 1, _INF, dtype=np.int64)
        value[terminal] = 0
        preds: list[list[int]] = [[] for _ in range(n_states + 1)]
        for s, row in enumerate(succ.tolist()):
            for t in set(row):
                if t != s:
                    preds[t].append(s)
        queue = deque([terminal])
        while queue:
            t = queue.popleft()
            for s in preds[t]:
                if value[s] == _INF:
                    value[s] = value[t] + 1
                    queue.append(s)
        self.value = value[:n_states]
        # Q-cost of each action: 1 + V(next); the no-op actions keep the state.
        q = np.empty((n_states, N_ACTIONS), dtype=np.float64)
        v_next = value[succ].astype(np.float64)
        v_next[v_next == _INF] = np.inf
        v_self = self.value.astype(np.float64)
        v_self[v_self == _INF] = np.inf
        q[:, LEFT], q[:, RIGHT], q[:, FORWARD], q[:, TOGGLE] = (1 + v_next[:, i] for i in range(4))
        q[:, PICKUP] = q[:, DROP] = q[:, DONE] = 1 + v_self
        best = q.min(axis=1, keepdims=True)
        is_opt = q <= best  # all-inf rows: every action counts as optimal
        self.optimal = (is_opt * (1 << np.arange(N_ACTIONS))).sum(axis=1).astype(np.int64).tolist()
        pref = np.array(_EXPERT_PREFERENCE)
        first = np.argmax(is_opt[:, pref], axis=1)
        self.expert = pref[first].tolist()
        self.value_list = self.value.tolist()

    def state_id(self, pos: tuple[int, int], direction: int, door_mask: int) -> int:
        return (door_mask * self.n_cells + self.cell_index[pos]) * 4 + direction


@dataclass(frozen=True, slots=True)
class GridState:
    """The oracle's snapshot: a layout's planner and the state id inside it."""

    planner: Planner
    sid: int

    @property
    def value(self) -> int:
        """Steps to the goal from here (a large number if unreachable)."""
        return self.planner.value_list[self.sid]


class ShortestPathExpert:
    """The optimal policy of the planner (ties broken forward, toggle, left, right)."""

    def __call__(self, state: GridState) -> int:
        return state.planner.expert[state.sid]


class ShortestPathOracle:
    """``C(s, a) = 1`` iff ``a`` is not optimal in ``s`` (Q*(s, a) < V*(s))."""

    def __call__(self, state: GridState, action: Any) -> bool:
        return not (state.planner.optimal[state.sid] >> int(action)) & 1

    def violating_action(self, state: GridState, rng: np.random.Generator) -> int | None:
        mask = state.planner.optimal[state.sid]
        bad = [a for a in range(N_ACTIONS) if not (mask >> a) & 1]
        return bad[int(rng.integers(len(bad)))] if bad else None


_PLANNERS: OrderedDict[bytes, Planner] = OrderedDict()
_PLANNER_CACHE_SIZE = 4096


def planner_for(grid: Any, start: tuple[int, int]) -> Planner:
    """The planner of a layout, cached by the grid's encoding and the start cell."""
    key = grid.encode().tobytes() + bytes(start)
    planner = _PLANNERS.get(key)
    if planner is None:
        planner = _PLANNERS[key] = Planner(grid, start)
        if len(_PLANNERS) > _PLANNER_CACHE_SIZE:
            _PLANNERS.popitem(last=False)
    else:
        _PLANNERS.move_to_end(key)
    return planner


class MiniGridTask(Task):
    """A MiniGrid environment with the planner's expert and oracle. Subclasses name the env."""

    gym_id: str
    discrete = True
    action_names = ACTION_NAMES
    train_seeds = range(0, 100_000)
    test_seeds = range(100_000, 100_200)
    val_seeds = range(100_200, 100_400)
    expert = ShortestPathExpert()
    oracle = ShortestPathOracle()

    def __init__(self, *, render_mode: str | None = None, **env_kwargs: Any) -> None:
        super().__init__(render_mode)
        self.env = gym.make(self.gym_id, render_mode=render_mode, **env_kwargs).unwrapped
        self.observation_space = self.env.observation_space["image"]
        self.action_space = gym.spaces.Discrete(N_ACTIONS)
        self.max_episode_steps = int(self.env.max_steps)
        self._planner: Planner | None = None
        self._doors: list[tuple[int, Door]] = []
        self._start_value = 1

    @classmethod
    def check_options(cls, options: dict[str, Any]) -> int | None:
        """The options are keywords of the MiniGrid env (its ``__init__`` and its bases'); the env is made
        with them (cheap) to check their values and read its ``max_steps``."""
        names: set[str] = set()
        for base in load_env_creator(gym.spec(cls.gym_id).entry_point).__mro__:
            if "__init__" in base.__dict__:  # an __init__ taking **kwargs passes them on to its base's
                found, any_keyword = keyword_names(base.__dict__["__init__"])
                names |= found
                if not any_keyword:
                    break
        unknown_options(cls.id, options, names - {"mission_space"})
        try:
            return int(gym.make(cls.gym_id, **options).unwrapped.max_steps)
        except Exception as err:  # noqa: BLE001 - MiniGrid raises TypeError, ValueError, AssertionError...
            raise ValueError(f"task {cls.id!r}: task_options {options} do not make {cls.gym_id} "
                             f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''})") from None

    def _reset(self, seed: int | None) -> tuple[np.ndarray, dict]:
        obs, _ = self.env.reset(seed=seed)
        self._planner = planner_for(self.env.grid, tuple(int(c) for c in self.env.agent_pos))
        self._doors = [
            (i, self.env.grid.get(*pos)) for pos, i in self._planner.door_index.items()
        ]
        self._start_value = max(self.state().value, 1)
        return obs["image"], {"success": False, "cost": 0.0, "route_completion": 0.0}

    def _step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, reward, terminated, truncated, _ = self.env.step(action)
        success = bool(terminated and reward > 0)
        if success:
            completion = 1.0
        else:
            completion = min(max(1.0 - self.state().value / self._start_value, 0.0), 1.0)
        info = {"success": success, "cost": 0.0, "route_completion": completion}
        return obs["image"], float(reward), bool(terminated), bool(truncated), info

    def state(self) -> GridState:
        env, planner = self.env, self._planner
        mask = 0
        for i, door in self._doors:
            if door.is_open:
                mask |= 1 << i
        return GridState(planner, planner.state_id(tuple(env.agent_pos), int(env.agent_dir), mask))

    def render(self) -> np.ndarray | None:
        return self.env.render()

    def screen_pose(self, state: GridState) -> tuple[float, float, float] | None:
        """The agent's cell centre on the full-grid frame and its facing (MiniGrid's 0 = right, 1 = down, ...)."""
        env = self.env.unwrapped
        if getattr(env, "agent_pov", False):
            return None
        (x, y), grid = env.agent_pos, env.grid
        return (x + 0.5) / grid.width, (y + 0.5) / grid.height, int(env.agent_dir) * np.pi / 2

    def close(self) -> None:
        self.env.close()


class EmptyRandom6x6(MiniGridTask):
    id = "minigrid-empty"
    gym_id = "MiniGrid-Empty-Random-6x6-v0"


class TwoRoom(MiniGridTask):
    id = "minigrid-tworoom"
    gym_id = "MiniGrid-MultiRoom-N2-S4-v0"


class FourRoom(MiniGridTask):
    id = "minigrid-fourroom"
    gym_id = "MiniGrid-MultiRoom-N4-S5-v1"


__all__ = ["EmptyRandom6x6", "FourRoom", "GridState", "MiniGridTask", "Planner", "TwoRoom"]
