"""runlog/cpu.py: a run's CPU time counts its child processes (a simulator, evaluation workers) once."""

import multiprocessing as mp
import os
import sys
import time

import pytest

import runlog.cpu
from runlog.cpu import cpu_model, live_descendants, measures_live_children, tree_cpu_time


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


@pytest.mark.parametrize(("cpuinfo", "model"), [
    ("processor\t: 0\ncpu family\t: 25\nmodel\t\t: 17\nmodel name\t: AMD EPYC 9R14\nflags\t: avx2\n\n"
     "processor\t: 1\nmodel name\t: not the first\n", "AMD EPYC 9R14 (family 25 model 17)"),
    ("processor\t: 0\nmodel name\t: Intel(R) Xeon(R) Platinum 8488C\ncpu family\t: 6\nmodel\t\t: 143\n",
     "Intel(R) Xeon(R) Platinum 8488C (family 6 model 143)"),
    ("processor\t: 0\nmodel name\t: ARMv8 Processor\n", "ARMv8 Processor"),  # no family: the name alone
], ids=["amd", "intel", "no-family"])
def test_the_cpu_model_names_the_first_processor_with_its_family_and_model(tmp_path, monkeypatch, cpuinfo, model):
    (tmp_path / "cpuinfo").write_text(cpuinfo)
    monkeypatch.setattr(runlog.cpu, "_PROC", tmp_path)
    cpu_model.cache_clear()
    try:
        assert cpu_model() == model
    finally:
        cpu_model.cache_clear()


def test_the_cpu_model_falls_back_to_the_platform_without_cpuinfo(tmp_path, monkeypatch):
    monkeypatch.setattr(runlog.cpu, "_PROC", tmp_path)  # no cpuinfo there
    monkeypatch.setattr(runlog.cpu.platform, "processor", lambda: "")
    cpu_model.cache_clear()
    try:
        assert cpu_model() == "unknown"
    finally:
        cpu_model.cache_clear()
