"""Pin OpenBLAS's CPU kernel where it would fuse a 2-vector dot (docs/design.md, "Numerics across CPUs").

numpy's BLAS (OpenBLAS, built with DYNAMIC_ARCH) picks a kernel for the CPU when numpy is first imported.
On an AVX-512 CPU it picks a SkylakeX-class kernel whose ``ddot`` fuses the multiply-adds of a short vector,
so ``np.dot`` and ``np.linalg.norm`` of 2-vectors differ in the last bit from the ordered sum
``a0 * b0 + a1 * b1`` that the AVX2 (Haswell) kernel gives (seen on an AMD EPYC, family 25 model 17, on
2026-12-21). highway-env's and MetaDrive's own code call them every step, so a seed's run would differ between
CPUs, and the fast paths (``tasks/highway/fast_road.py``, ``tasks/metadrive/fast.py``), which inline the
ordered sum, check it and fall back to the stock code. Imported first by :mod:`pvp_hitl`, this module sets
``OPENBLAS_CORETYPE=Haswell`` on an x86-64 CPU with AVX2 and FMA, unless the variable is set (the user's
choice wins) or numpy is already imported (its kernel is chosen: setting it then would give this process's
child processes, a simulator or evaluation workers, another kernel than the parent's).
"""

from __future__ import annotations

import os
import platform
import sys

KERNEL = "Haswell"


def cpu_flags() -> set[str]:
    """The CPU's feature flags (Linux ``/proc/cpuinfo``; empty elsewhere)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def pin() -> str | None:
    """Set ``OPENBLAS_CORETYPE`` to :data:`KERNEL` where the module doc says; returns the value in effect."""
    if ("OPENBLAS_CORETYPE" not in os.environ and "numpy" not in sys.modules
            and platform.machine() in ("x86_64", "AMD64") and {"avx2", "fma"} <= cpu_flags()):
        os.environ["OPENBLAS_CORETYPE"] = KERNEL
    return os.environ.get("OPENBLAS_CORETYPE")


pin()
