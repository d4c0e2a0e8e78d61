"""weights.pt and best.pt carry the digest of their tensors; a damaged, non-finite or foreign file is refused."""

import io

import pytest
import torch

from pvp_hitl.run.weights import load_weights_file, save_weights, torch_error, weights_digest


def _weights():
    g = torch.Generator().manual_seed(0)
    return {"q.weight": torch.randn(64, 32, generator=g), "q.bias": torch.zeros(64), "steps": torch.tensor(3),
            "half": torch.randn(8, generator=g).to(torch.bfloat16)}


def test_weights_stay_a_plain_torch_file_that_carries_its_digest(tmp_path):
    w = _weights()
    digest = save_weights(tmp_path / "weights.pt", w)
    plain = torch.load(tmp_path / "weights.pt", weights_only=True)  # what users and benchmarks do
    assert all(torch.equal(plain[k], w[k]) for k in w)
    loaded, carried = load_weights_file(tmp_path / "weights.pt")
    assert carried == digest == weights_digest(w) and all(torch.equal(loaded[k], w[k]) for k in w)


def test_flipped_bytes_in_the_tensors_are_refused_naming_the_file(tmp_path):
    path = tmp_path / "weights.pt"
    save_weights(path, _weights())
    data = bytearray(path.read_bytes())
    start = data.index(b"archive/data/0") + 200  # inside the first tensor's bytes
    for i in range(42):
        data[start + 13 * i] ^= 0x40
    path.write_bytes(bytes(data))
    assert torch.load(path, weights_only=True)  # torch itself reads the damaged file without a word
    with pytest.raises(ValueError, match=rf"{path} is corrupt: its tensors do not match the SHA-256"):
        load_weights_file(path)


def test_weights_that_are_not_finite_are_refused(tmp_path):
    w = _weights()
    w["q.weight"][3, 4] = float("nan")
    save_weights(tmp_path / "weights.pt", w)
    with pytest.raises(ValueError, match=r"tensor q.weight holds 1 NaN or infinite values of 2048"):
        load_weights_file(tmp_path / "weights.pt")
    torch.save({"q.weight": torch.full((2, 2), float("inf"))}, tmp_path / "old.pt")
    with pytest.raises(ValueError, match=r"old.pt: tensor .* NaN or infinite"):  # a file without a digest too
        load_weights_file(tmp_path / "old.pt")


def test_a_file_holding_an_int_or_garbage_is_a_one_line_error_naming_it(tmp_path):
    torch.save(7, tmp_path / "int.pt")
    with pytest.raises(ValueError, match=r"int.pt holds int that is not a dict of named tensors"):
        load_weights_file(tmp_path / "int.pt")
    (tmp_path / "junk.pt").write_bytes(b"PK\x03\x04" + b"\x00" * 64)
    with pytest.raises(ValueError, match=r"cannot read .*junk.pt: ") as err:
        load_weights_file(tmp_path / "junk.pt")
    assert "\n" not in str(err.value)


class Code:
    """Not a tensor: torch's weights-only loader refuses to unpickle it."""


def test_a_torch_error_is_one_line_without_colours_or_advice_to_unpickle():
    buf = io.BytesIO()
    torch.save({"x": Code()}, buf)
    buf.seek(0)
    with pytest.raises(Exception) as err:
        torch.load(buf, weights_only=True)
    text = torch_error(err.value)
    assert "Unsupported global" in text and "\n" not in text and "\x1b" not in text
    assert "weights_only" not in text and "will likely succeed" not in text
