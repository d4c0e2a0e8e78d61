"""``weights.pt`` and ``best.pt``: a policy's tensors that carry their own digest (docs/design.md, "Runs").

The file is an ordinary ``torch.save`` of ``{name: tensor}`` (``torch.load(path, weights_only=True)`` reads
it); its zip comment holds the SHA-256 of the tensors (names, dtypes, shapes, bytes). :func:`load_weights_file`
refuses a file whose tensors do not match it, that is not a dict of tensors, or whose tensors are not finite.
"""

from __future__ import annotations

import hashlib
import io
import re
import zipfile
from pathlib import Path

import torch

from runlog.atomic import write_bytes

COMMENT = b"pvp-hitl weights sha256="
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def torch_error(err: BaseException) -> str:
    """The first line of a torch loading error, without terminal colours or torch's advice to unpickle code."""
    text = _ANSI.sub("", str(err)).strip()
    detail = re.search(r"WeightsUnpickler error:\s*(\S[^\n]*)", text)
    if detail:  # torch's advice (weights_only=False "will likely succeed") is not ours to give
        return f"the weights-only loader refused it ({detail.group(1).split('. Please use')[0].rstrip('. ')})"
    return text.splitlines()[0].rstrip(". ") if text else type(err).__name__


def weights_digest(weights: dict[str, torch.Tensor]) -> str:
    """SHA-256 of a dict of tensors: each name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(weights):
        t = weights[name].detach().cpu().contiguous()
        h.update(f"{name}\0{t.dtype}\0{tuple(t.shape)}\0".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


def save_weights(path: str | Path, weights: dict[str, torch.Tensor]) -> str:
    """Write ``weights`` to ``path`` atomically with their digest in the zip comment; returns the digest."""
    digest = weights_digest(weights)
    buf = io.BytesIO()
    torch.save(weights, buf)
    with zipfile.ZipFile(buf, "a") as zf:
        zf.comment = COMMENT + digest.encode()
    write_bytes(path, buf.getvalue())
    return digest


def load_weights_file(path: str | Path) -> tuple[dict[str, torch.Tensor], str | None]:
    """The tensors of ``path`` and their digest (None for a file written before weights carried one).

    Raises ValueError naming the file if it cannot be read, is not a dict of tensors, does not match its
    digest, or holds a NaN or an infinity.
    """
    path = Path(path)
    data = path.read_bytes()
    try:
        weights = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
        comment = zipfile.ZipFile(io.BytesIO(data)).comment
    except Exception as err:  # torch and zipfile raise several types for a damaged file
        raise ValueError(f"cannot read {path}: {torch_error(err)}") from None
    if not isinstance(weights, dict) or not all(isinstance(k, str) and isinstance(v, torch.Tensor)
                                                for k, v in weights.items()):
        raise ValueError(f"{path} holds {type(weights).__name__ if not isinstance(weights, dict) else 'a dict'} "
                         "that is not a dict of named tensors (not a policy's weights)")
    recorded = comment[len(COMMENT):].decode("ascii", "replace") if comment.startswith(COMMENT) else None
    digest = weights_digest(weights)
    if recorded is not None and recorded != digest:
        raise ValueError(f"{path} is corrupt: its tensors do not match the SHA-256 they were written with")
    for name, t in weights.items():
        if t.is_floating_point() or t.is_complex():
            bad = int((~torch.isfinite(t)).sum())
            if bad:
                raise ValueError(f"{path}: tensor {name} holds {bad} NaN or infinite values of {t.numel()}; "
                                 "weights that are not finite are refused")
    return weights, digest if recorded is not None else None


__all__ = ["load_weights_file", "save_weights", "torch_error", "weights_digest"]
