"""runlog/cpu.py: a run's CPU time counts its child processes (a simulator, evaluation workers) once."""

import multiprocessing as mp
import os
import sys
import time

import pytest

from runlog.cpu import live_descendants, measures_live_children, tree_cpu_time


def _burn(seconds: float, done, release) -> None:
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass
    done.set()
    release.wait(30)


@pytest.mark.skipif(sys.platform != "linux", reason="live children are read from Linux's /proc")
def test_a_live_childs_cpu_counts_and_moves_to_the_reaped_total_when_it_is_joined_without_double_counting():
    assert measures_live_children()  # Linux with CONFIG_PROC_CHILDREN, as every CI machine here
    ctx = mp.get_context("spawn")
    done, release = ctx.Event(), ctx.Event()
    start, own = tree_cpu_time(), time.process_time()
    child = ctx.Process(target=_burn, args=(0.6, done, release))
    child.start()
    assert done.wait(60)
    alive = tree_cpu_time() - start
    assert child.pid in live_descendants()
    assert alive >= 0.55  # the child's burn, while it runs: process_time alone misses it
    assert time.process_time() - own < alive - 0.4
    release.set()
    child.join(30)
    assert child.pid not in live_descendants()
    reaped = tree_cpu_time() - start
    assert alive - 0.05 <= reaped < alive + 0.5  # once: moved from the live sum to the reaped children's total


def test_without_children_it_is_this_processs_cpu_time():
    before_tree, before = tree_cpu_time(), time.process_time()
    x = 0
    for i in range(2_000_000):
        x += i
    grown, own = tree_cpu_time() - before_tree, time.process_time() - before
    assert own > 0 and grown == pytest.approx(own, abs=0.05)  # an idle child (a forkserver) adds nothing
    assert os.getpid() not in live_descendants()
