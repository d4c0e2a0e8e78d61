"""Comparing two runs of one config, file by file (``pvp-hitl reproduce``; docs/design.md, "Reproducing a run").

:func:`compare_files` sets the digests one sealed summary records (``runlog.manifest.seal``) against another's;
:func:`first_difference` names the first line where two logs part. No torch.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from runlog.manifest import FILES, short_digest

COMPARED = ("steps.csv", "eval.csv", "weights.pt", "best.pt")  # what a run made again must repeat, bit for bit


def _described(rec: dict[str, Any]) -> str:
    if "tensors_sha256" in rec:
        return f"tensors SHA-256 {short_digest(rec['tensors_sha256'])}"
    return f"{rec.get('rows')} rows, SHA-256 {short_digest(rec.get('sha256'))}"


def compare_files(original: dict[str, Any], again: dict[str, Any]) -> list[tuple[str, bool, str]]:
    """The files of :data:`COMPARED` that the sealed summary ``original`` records, each against the sealed
    summary ``again`` of the same config run a second time: ``(name, same, what)``, ``what`` the digests."""
    out = []
    for name in COMPARED:
        want = original[FILES].get(name)
        if want is None:
            continue
        got = again[FILES].get(name)
        if got is None:
            out.append((name, False, f"not written; the run sealed {_described(want)}"))
        elif got == want:
            out.append((name, True, _described(got)))
        else:
            out.append((name, False, f"{_described(got)}; the run sealed {_described(want)}"))
    return out


def first_difference(a: str | Path, b: str | Path) -> int | None:
    """The number (from 1) of the first line where the text files ``a`` and ``b`` differ (one ending first
    counts); None where they are the same."""
    with open(a, "rb") as fa, open(b, "rb") as fb:
        for number, (x, y) in enumerate(zip(_lines(fa), _lines(fb), strict=True), start=1):
            if x != y:
                return number
    return None


def _lines(f: Any) -> Iterable[bytes | None]:
    yield from f
    yield None  # the end, so that a file ending first differs there


__all__ = ["COMPARED", "compare_files", "first_difference"]
