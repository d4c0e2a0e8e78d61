"""pvp_hitl/_blas.py: numpy's BLAS kernel pinned so that a 2-vector dot is the ordered sum on every x86-64 CPU."""

import os
import subprocess
import sys

import pytest

from pvp_hitl._blas import KERNEL, cpu_flags

PROBE = """
import os, sys
{before}
import pvp_hitl
from pvp_hitl.tasks.highway.fast_road import numerics_match
from pvp_hitl.tasks.metadrive.fast_lanes import numerics_match as metadrive_match
print(os.environ.get("OPENBLAS_CORETYPE"), numerics_match(), metadrive_match())
"""
PINNABLE = sys.platform == "linux" and os.uname().machine == "x86_64" and {"avx2", "fma"} <= cpu_flags()


def _probe(before: str = "", **env: str) -> list[str]:
    clean = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"} | env
    out = subprocess.run([sys.executable, "-c", PROBE.format(before=before)], env=clean, capture_output=True,
                         text=True, check=True).stdout
    return out.split()


@pytest.mark.skipif(not PINNABLE, reason="the pin applies to x86-64 Linux CPUs with AVX2 and FMA")
def test_importing_pvp_hitl_first_pins_the_avx2_kernel_and_the_fast_paths_numerics_hold():
    assert _probe() == [KERNEL, "True", "True"]


def test_a_kernel_the_user_chose_is_kept():
    assert _probe(OPENBLAS_CORETYPE="Sandybridge")[0] == "Sandybridge"


def test_numpy_imported_first_keeps_its_kernel_and_children_are_not_given_another():
    assert _probe(before="import numpy")[0] == "None"
