"""The same-result fast simulation of the highway tasks (pvp_hitl/tasks/highway/fast_road.py, issue 29): run
side by side with highway-env's own code from the same seeds, every float comes out bit for bit the same."""

import numpy as np
import pytest
from highway_env.road.road import Road
from highway_env.vehicle.behavior import IDMVehicle

from pvp_hitl.tasks import make_task
from pvp_hitl.tasks.highway.fast_road import FastRoad, numerics_match


def _stock_and_fast(task_id, **config):
    """The task on highway-env's own Road (and its Kinematics array and reward), and on FastRoad."""
    stock, fast = make_task(task_id, **config), make_task(task_id, **config)
    stock.env.config["fast_road"] = False
    stock.env.task_reward = stock.env.task_observation = False
    return stock, fast


def _bits(x) -> bytes:
    return np.float64(x).tobytes()  # -0.0 and 0.0 differ here


def _vehicles(task) -> list:
    return [(v.position.tobytes(), _bits(v.speed), _bits(v.heading), v.lane_index, bool(v.crashed),
             getattr(v, "target_lane_index", None), _bits(getattr(v, "timer", 0.0)))
            for v in task.env.road.vehicles]


def _state(task) -> list:
    s = task.state()
    return [np.asarray(getattr(s, f)).tobytes() for f in s.__dataclass_fields__]


def _same(stock, fast, out_stock, out_fast) -> None:
    (obs_s, *rest_s), (obs_f, *rest_f) = out_stock, out_fast
    assert obs_s.dtype == obs_f.dtype and obs_s.tobytes() == obs_f.tobytes()
    assert [_bits(x) if isinstance(x, float) else x for x in rest_s[:-1]] == [
        _bits(x) if isinstance(x, float) else x for x in rest_f[:-1]]  # reward, terminated, truncated
    info_s, info_f = rest_s[-1], rest_f[-1]
    assert info_s.keys() == info_f.keys() and all(_bits(info_s[k]) == _bits(info_f[k]) for k in info_s)
    assert _vehicles(stock) == _vehicles(fast)
    assert _state(stock) == _state(fast)


def _policy(kind, rng):
    if kind == "expert":
        return lambda task: task.expert(task.state())
    if kind == "throttle":  # straight at full throttle, into the car ahead
        return lambda task: np.array([0.0, 1.0], dtype=np.float32)
    return lambda task: rng.uniform(-1.0, 1.0, 2).astype(np.float32)


@pytest.mark.parametrize(("task_id", "kind", "config"), [
    ("highway", "expert", {}), ("highway", "random", {}), ("highway", "throttle", {}),
    ("highway", "expert", {"observation_kind": "kinematics", "traffic_lane_change": True,
                           "traffic_speed": [22.0, 34.0]}),  # some above the speed limit, 30 m/s
    ("highway-easy", "expert", {}), ("highway-easy", "random", {}), ("highway-easy", "throttle", {})],
    ids=["highway-expert", "highway-random", "highway-throttle", "highway-kinematics-mobil-fast-traffic",
         "easy-expert", "easy-random", "easy-throttle"])
def test_fast_simulation_is_bit_identical_to_highway_env(task_id, kind, config):
    stock, fast = _stock_and_fast(task_id, **config)
    rng, seed, episodes, lane_changes, crashes = np.random.default_rng(7), 11, 0, 0, 0
    _same(stock, fast, stock.reset(seed=seed), fast.reset(seed=seed))
    policy = _policy(kind, rng)
    for _ in range(200):
        action = policy(stock)
        out_stock, out_fast = stock.step(action), fast.step(action)
        _same(stock, fast, out_stock, out_fast)
        lane_changes += sum(isinstance(v, IDMVehicle) and v.lane_index != v.target_lane_index
                            for v in fast.env.road.vehicles)
        crashes += out_fast[4]["crashed"]
        if out_fast[2] or out_fast[3]:
            seed, episodes = seed + 1, episodes + 1
            _same(stock, fast, stock.reset(seed=seed), fast.reset(seed=seed))
    assert isinstance(fast.env.road, FastRoad) and fast.env.road.fast(), "the fast path did not run"
    assert type(stock.env.road) is Road
    assert episodes >= 1 if kind != "expert" else True  # resets too
    assert crashes > 0 if kind == "throttle" else True
    assert lane_changes > 0 if (task_id == "highway-easy" or config.get("traffic_lane_change")) else True


@pytest.mark.parametrize("task_id", ["highway", "highway-easy"])
def test_crashed_vehicles_move_as_in_highway_env(task_id):
    """After a crash (the task's episode is over) the simulator's impact and braking of the crashed."""
    stock, fast = _stock_and_fast(task_id)
    fast.env.task_reward = False  # highway-env's reward, stepped directly
    for task in (stock, fast):
        task.reset(seed=3)
        while not task.env.vehicle.crashed:
            task.env.step(np.array([1.0, 0.0], dtype=np.float32))  # highway-env's order: full throttle
    assert _vehicles(stock) == _vehicles(fast)
    for _ in range(30):
        out_stock = stock.env.step(np.array([0.3, 0.2], dtype=np.float32))
        out_fast = fast.env.step(np.array([0.3, 0.2], dtype=np.float32))
        assert _bits(out_stock[1]) == _bits(out_fast[1]) and out_stock[2] == out_fast[2]
        assert _vehicles(stock) == _vehicles(fast)
    assert sum(v.crashed for v in fast.env.road.vehicles) >= 2


def test_other_vehicle_classes_fall_back_to_highway_env():
    stock, fast = _stock_and_fast("highway-easy", other_vehicles_type="highway_env.vehicle.behavior.AggressiveVehicle")
    for task in (stock, fast):
        task.reset(seed=5)
    assert not fast.env.road.fast()
    for _ in range(40):
        action = fast.expert(fast.state())
        _same(stock, fast, stock.step(action), fast.step(action))


def test_numpy_agrees_with_itself_here():
    """Else FastRoad runs the stock code and the speed-up is lost on this machine (results stay the same)."""
    assert numerics_match()
