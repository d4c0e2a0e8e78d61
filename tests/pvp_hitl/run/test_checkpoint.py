"""Checkpoint files through the public functions: round trips, atomic replacement, safe loading."""

from __future__ import annotations

import json
import os
import pickle

import pytest
import torch

from pvp_hitl.run.checkpoint import (
    CheckpointError,
    complete_interrupted_save,
    load_checkpoint,
    pending_path,
    previous_path,
    save_checkpoint,
    write_json,
)


def _state() -> dict:
    g = torch.Generator().manual_seed(0)
    big = torch.randn(6, 4, generator=g)
    return {
        "learner": {"q": {"weight": torch.randn(3, 5, generator=g), "bias": torch.zeros(5)},
                    "steps": torch.tensor(17), "view": big[:, 1]},  # a strided view of a larger storage
        "buffers": {"human": {"size": 4, "pos": 0, "obs": torch.randint(0, 11, (4, 7, 7, 3), dtype=torch.uint8),
                              "action": torch.arange(4, dtype=torch.int64), "done": torch.tensor([0.0, -0.0, 1, 0]),
                              "flags": torch.tensor([True, False, True, True])}},
        "counters": json.dumps({"step": 120, "episode": 3}),
        "name": "run-α", "ratio": 0.25, "n": 3, "nothing": None, "list": [1, "two", 3.0, [4]], "empty": {},
    }


def _bytes(t: torch.Tensor) -> bytes:
    return t.detach().contiguous().numpy().tobytes()


def _assert_same(a, b, where="state"):
    assert type(a) is type(b), where
    if isinstance(a, torch.Tensor):
        assert (a.dtype, a.shape) == (b.dtype, b.shape), where
        assert _bytes(a) == _bytes(b), where
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def test_save_load_round_trip_of_nested_tensors_numbers_and_strings(tmp_path):
    path = tmp_path / "checkpoint.pt"
    state = _state()
    save_checkpoint(path, state)
    _assert_same(state, load_checkpoint(str(path)))  # str or Path
    assert load_checkpoint(path)["buffers"]["human"]["done"][1].item() == 0.0
    assert torch.signbit(load_checkpoint(path)["buffers"]["human"]["done"][1])  # -0.0 stays -0.0


def test_saving_again_replaces_the_checkpoint_and_keeps_the_one_before(tmp_path):
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, {"step": 1, "w": torch.ones(3)})
    save_checkpoint(path, {"step": 2, "w": torch.zeros(2)})
    save_checkpoint(path, {"step": 3, "w": torch.zeros(1)})
    _assert_same(load_checkpoint(path), {"step": 3, "w": torch.zeros(1)})
    _assert_same(load_checkpoint(previous_path(path)), {"step": 2, "w": torch.zeros(2)})
    assert sorted(os.listdir(tmp_path)) == ["checkpoint.prev.pt", "checkpoint.pt"]


def test_a_checkpoint_with_flipped_bytes_is_refused(tmp_path):
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, {"step": 1, "w": torch.arange(1000.0)})
    data = bytearray(path.read_bytes())
    for i in range(200, 220):  # 20 bytes inside the payload
        data[-i] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="corrupt: its SHA-256 does not match"):
        load_checkpoint(path)


def _failing_save(error: BaseException):
    def save(obj, f, *args, **kwargs):
        f.write(b"PK\x03\x04 a torn zip archive")  # partial bytes, then the failure
        f.flush()
        raise error

    return save


@pytest.mark.parametrize("error", [OSError(28, "No space left on device"), KeyboardInterrupt()])
def test_a_failure_mid_write_leaves_the_old_checkpoint_intact_and_propagates(tmp_path, monkeypatch, error):
    path = tmp_path / "checkpoint.pt"
    old = {"step": 1, "w": torch.arange(5.0)}
    save_checkpoint(path, old)
    old_bytes = path.read_bytes()
    monkeypatch.setattr(torch, "save", _failing_save(error))
    with pytest.raises(type(error)) as raised:
        save_checkpoint(path, {"step": 2, "w": torch.zeros(5)})
    assert raised.value is error
    monkeypatch.undo()
    assert path.read_bytes() == old_bytes
    _assert_same(load_checkpoint(path), old)
    assert sorted(os.listdir(tmp_path)) == ["checkpoint.pt"]  # no temporary file left behind


@pytest.mark.parametrize("killed_after_first_rename", [False, True])
def test_a_save_killed_before_its_new_file_was_moved_in_place_is_completed(tmp_path, killed_after_first_rename):
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, {"n": 1})
    save_checkpoint(path, {"n": 2})
    save_checkpoint(tmp_path / "other.pt", {"n": 3})
    os.replace(tmp_path / "other.pt", pending_path(path))  # the third save, killed before its renames
    if killed_after_first_rename:
        os.replace(path, previous_path(path))
    complete_interrupted_save(path)
    assert load_checkpoint(path)["n"] == 3 and load_checkpoint(previous_path(path))["n"] == 2
    assert not pending_path(path).exists()


def test_a_failed_first_write_leaves_no_file(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    monkeypatch.setattr(torch, "save", _failing_save(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):
        save_checkpoint(path, {"step": 1})
    assert os.listdir(tmp_path) == []
    monkeypatch.undo()
    with pytest.raises(ValueError, match="checkpoint.pt"):
        load_checkpoint(path)


class Arbitrary:
    """Any class instance: loading it would need unpickling code."""

    def __init__(self) -> None:
        self.x = 1


class RunsACommand:
    def __init__(self, marker) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


@pytest.mark.parametrize("payload", ["instance", "os.system"])
@pytest.mark.parametrize("fmt", ["torch", "pickle"])
def test_files_holding_pickled_objects_are_refused(tmp_path, payload, fmt):
    marker = tmp_path / "pwned"
    obj = Arbitrary() if payload == "instance" else RunsACommand(marker)
    path = tmp_path / "evil.pt"
    state = {"step": 1, "learner": {"w": torch.ones(2), "x": obj}}
    if fmt == "torch":
        torch.save(state, path)
    else:
        path.write_bytes(pickle.dumps(state, protocol=2))
    with pytest.raises(ValueError, match="evil.pt"):
        load_checkpoint(path)
    assert not marker.exists()


def test_a_missing_or_corrupt_file_raises_value_error_naming_the_path(tmp_path):
    missing = tmp_path / "nowhere" / "checkpoint.pt"
    with pytest.raises(ValueError, match="nowhere"):
        load_checkpoint(missing)
    path = tmp_path / "torn.pt"
    save_checkpoint(path, _state())
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(ValueError, match="torn.pt"):
        load_checkpoint(path)


def test_a_checkpoint_with_a_damaged_header_is_one_line_without_torchs_advice(tmp_path):
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, _state())
    data = bytearray(path.read_bytes())
    data[0] ^= 0x40  # the magic gone: read as a file of an earlier version, which torch refuses
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(path)
    text = str(err.value)
    assert text.startswith(f"cannot read checkpoint {path}: ") and "\n" not in text and "\x1b" not in text
    assert "weights_only" not in text and "will likely succeed" not in text


def test_write_json_round_trip_and_replace(tmp_path):
    path = tmp_path / "summary.json"
    data = {"b": [1, 2.5, None, True], "a": {"nested": "ü", "x": 0}, "n": 3}
    write_json(path, data)
    assert json.loads(path.read_text()) == data
    write_json(str(path), {"n": 4})
    assert json.loads(path.read_text()) == {"n": 4}
    assert sorted(os.listdir(tmp_path)) == ["summary.json"]


def test_write_json_of_an_unserialisable_object_keeps_the_old_file(tmp_path):
    path = tmp_path / "summary.json"
    write_json(path, {"ok": 1})
    before = path.read_bytes()
    with pytest.raises(TypeError):
        write_json(path, {"bad": object()})
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["summary.json"]
