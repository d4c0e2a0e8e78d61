"""One torch thread while a run of ours computes, the caller's count afterwards (docs/design.md, "The batched
engine"): small networks run faster on one thread, and a notebook that imports or calls the library keeps
its own setting."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def one_thread() -> Iterator[None]:
    """``torch.set_num_threads(1)`` for the ``with`` block; the previous count is restored on exit."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)
