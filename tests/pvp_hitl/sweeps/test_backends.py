"""The sweep backends (pvp_hitl/sweeps/backends.py): Ray addresses, and the Ray backend giving the local pool's
results."""

from __future__ import annotations

import pytest

from pvp_hitl.sweeps import driver
from pvp_hitl.sweeps.backends import _host_port
from tests.extras import require
from tests.pvp_hitl.sweeps.tiny import drop_timing, spec, steps_logged


def test_address_parsing():
    assert _host_port("127.0.0.1:6380") == ("127.0.0.1", 6380)
    assert _host_port("ray://head.example:10002") == ("head.example", 10002)
    assert _host_port("ray://head") == ("head", 10001)
    assert _host_port("[::1]:6379") == ("::1", 6379)
    assert _host_port("auto") is None
    with pytest.raises(ValueError, match="bad Ray address"):
        _host_port("head:port")


def test_ray_backend_gives_the_same_results_as_the_local_pool(grid, tmp_path):
    ray = require("ray", "ray")
    out_local, local = grid
    part = {"human.epsilon": [0.1], "algo": ["pvp", "dqn"], "seed": [1]}
    try:
        df = driver.run(spec(part), tmp_path / "ray", backend="ray", workers=2, progress=False)
    finally:
        if ray.is_initialized():
            ray.shutdown()
    assert len(df) == 2 and set(df["status"]) == {"done"}
    expected = local.set_index("id")["summary"]
    for _, r in df.iterrows():
        assert drop_timing(r["summary"]) == drop_timing(expected[r["id"]])
        assert steps_logged(tmp_path / "ray" / "runs" / r["id"]) == list(range(150))

