"""pvp_hitl/sweeps/orphans.py: a process below the sweep's driver ends when its parent dies (PR_SET_PDEATHSIG)
or when the driver's pid is gone (the watch thread), real processes on Linux."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

# A middle process starts a grandchild that asks to die with its parent, prints the grandchild's pid, exits.
MIDDLE = """
import subprocess, sys
child = subprocess.Popen([sys.executable, "-c", sys.argv[1]], stdout=subprocess.PIPE, text=True)
assert child.stdout.readline().strip() == "ready"
print(child.pid, flush=True)
"""
GRANDCHILD = """
import signal, time
from pvp_hitl.sweeps.orphans import die_with_parent
assert die_with_parent(signal.SIGKILL)
print("ready", flush=True)
time.sleep(60)
"""


def _alive(pid: int) -> bool:
    """Running, not a zombie waiting for a reaper that never comes (a container's init)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_a_process_that_asked_to_die_with_its_parent_ends_when_the_parent_exits():
    middle = subprocess.run([sys.executable, "-c", MIDDLE, GRANDCHILD], cwd=ROOT, capture_output=True, text=True,
                            timeout=60)
    pid = int(middle.stdout.strip())
    deadline = time.time() + 20
    while _alive(pid) and time.time() < deadline:
        time.sleep(0.05)
    alive = _alive(pid)
    if alive:
        os.kill(pid, signal.SIGKILL)  # leave nothing behind
    assert not alive, "the grandchild outlived its parent"


def test_the_watch_thread_kills_its_process_once_the_watched_pid_is_gone():
    driver = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(1)"])
    watcher = subprocess.Popen([sys.executable, "-c",
                                "import time\nfrom pvp_hitl.sweeps.orphans import watch_driver\n"
                                f"watch_driver({driver.pid}, interval=0.05)\ntime.sleep(30)\nprint('outlived')"],
                               cwd=ROOT, stdout=subprocess.PIPE, text=True)
    driver.wait()  # reaped: its pid is gone, not a zombie
    out, _ = watcher.communicate(timeout=60)
    assert watcher.returncode == -signal.SIGKILL and "outlived" not in out
