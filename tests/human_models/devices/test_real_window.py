"""A person at the keyboard in a real window: Xvfb, key events through XTEST (xdotool), ``pvp-hitl train``.

Each test starts its own X server. The keys' steps are read back from ``steps.csv``, which a person's run
writes row by row.
"""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from human_models.devices.window import HEIGHT, WIDTH
from tests.human_models.devices.xsession import EXIT_ROWS, ROOT, PersonRun, XClient, Xvfb, xdotool

MINIGRID_KEYS = {"Return": None, "Left": 0, "Right": 1, "Up": 2, "p": 3, "d": 4, "t": 5}  # None: approve


def minigrid_args(out: Path, steps: int) -> list[str]:
    return ["train", "--task", "minigrid-empty", "--algo", "pvp", "--steps", str(steps), "--seed", "0",
            "--human", "keyboard", "--eval-every", "0", "--eval-episodes", "1", "--no-progress",
            "--set", "learner.batch_size=4", "--set", "learner.learning_starts=4", "--out", str(out)]


def check_minigrid_rows(rows: list[dict], keys: list[str]) -> None:
    """Each row is the step its key answered: Enter approves the novice, an action key takes over with it."""
    assert len(rows) == len(keys)
    for row, key in zip(rows, keys, strict=True):
        action = MINIGRID_KEYS[key]
        if action is None:
            assert (row["intervene"], row["action_behavior"]) == ("0", row["action_novice"]), (key, row)
        else:
            assert row["intervene"] == "1" and row["action_human"] == row["action_behavior"] == str(action), (key, row)


def not_blank(image: np.ndarray) -> bool:
    """More than a few colours, and the frame area (above the HUD) not one flat colour."""
    colours = len(np.unique(image.reshape(-1, 3), axis=0))
    return colours > 20 and float(image[:400].std()) > 10


def screenshot(display: str, window: int, name: str, tmp_path: Path) -> np.ndarray:
    """The window as the screen shows it; saved as NAME.png in tmp_path (and in PVP_HITL_SCREENSHOTS if set)."""
    from PIL import Image

    geometry = dict(line.split("=") for line in xdotool(display, "getwindowgeometry", "--shell", str(window)).split())
    x, y = int(geometry["X"]), int(geometry["Y"])
    client = XClient(display)
    try:
        image = client.screenshot(x + WIDTH, y + HEIGHT)[y:, x:]
    finally:
        client.close()
    Image.fromarray(image).save(tmp_path / f"{name}.png")
    if os.environ.get("PVP_HITL_SCREENSHOTS"):
        shutil.copy(tmp_path / f"{name}.png", Path(os.environ["PVP_HITL_SCREENSHOTS"]) / f"{name}.png")
    return image


def test_minigrid_keys_reach_steps_csv_a_sigint_checkpoints_and_resume_continues(xvfb, tmp_path):
    out = tmp_path / "run"
    first, then = ["Return", "Up", "Left", "Return", "t", "Right"], ["Up", "Return", "d", "p"]
    run = PersonRun(xvfb.display, out, minigrid_args(out, len(first) + len(then)))
    run.find_window()
    check_minigrid_rows(run.press_each(first[:3]), first[:3])
    assert not_blank(screenshot(xvfb.display, run.window, "minigrid", tmp_path))
    run.press_each(first[3:], start=3)
    run.signal(signal.SIGINT)
    assert run.wait() == 130, run.stderr
    assert "stopped by SIGINT at step 6" in run.stderr and (out / "checkpoint.pt").exists()
    assert run.summary()["stopped_by"] == "SIGINT" and run.summary()["total_steps"] == 6

    again = PersonRun(xvfb.display, out, ["train", "--resume", str(out), "--no-progress"])
    again.find_window()
    rows = again.press_each(then, start=6)
    assert again.wait() == 0, again.stderr
    check_minigrid_rows(rows, first + then)
    assert [int(r["step"]) for r in rows] == list(range(10))
    assert again.summary()["total_steps"] == 10 and again.summary()["stopped_by"] is None
    assert again.summary()["human_steps"] == sum(MINIGRID_KEYS[k] is not None for k in first + then)


def test_highway_takes_over_while_shift_is_held_and_sigterm_checkpoints(xvfb, tmp_path):
    out = tmp_path / "run"
    run = PersonRun(xvfb.display, out, [
        "train", "--task", "highway", "--algo", "pvp", "--steps", "400", "--seed", "0", "--human", "keyboard",
        "--human-rate", "20", "--eval-every", "0", "--eval-episodes", "1", "--no-progress", "--out", str(out)])
    run.find_window()
    n0 = len(run.wait_rows(5))
    run.keydown("shift", "Right")
    run.wait_rows(n0 + 14)
    assert not_blank(screenshot(xvfb.display, run.window, "highway", tmp_path))
    n1 = len(run.rows())
    run.keyup("shift", "Right")
    run.wait_rows(n1 + 20)
    run.signal(signal.SIGTERM)
    assert run.wait() == 143, run.stderr
    rows = run.rows()
    summary = run.summary()
    assert summary["stopped_by"] == "SIGTERM" and summary["total_steps"] == len(rows)
    assert (out / "checkpoint.pt").exists()
    intervene = [r["intervene"] for r in rows]
    assert set(intervene[:n0]) == {"0"}  # before any key
    held = rows[n0 + 2:n1]  # a key takes effect at the next step the device reads it
    assert {r["intervene"] for r in held} == {"1"}
    steer = [float(r["action_human_0"]) for r in held]
    assert all(s > 0 for s in steer) and max(steer) == pytest.approx(1.0)  # Right ramps to full steering
    assert set(intervene[n1 + 10:]) == {"0"}  # released (within 0.5 s at 20 steps per second)
    assert summary["human_steps"] == intervene.count("1")


def evaluating_banner(image: np.ndarray) -> bool:
    """The EVALUATING banner's colour in the middle of the frame (MiniGrid draws none of it there)."""
    from human_models.devices.window import FRAME_H, FRAME_W, HIGHLIGHT

    middle = image[FRAME_H // 2 - 40:FRAME_H // 2 + 40, FRAME_W // 2 - 200:FRAME_W // 2 + 200]
    return bool(np.all(middle == HIGHLIGHT, axis=-1).any())


def test_the_window_redraws_during_an_evaluation_drops_its_keys_and_esc_stops_after_it(xvfb, tmp_path):
    out = tmp_path / "run"
    args = minigrid_args(out, 10)
    # an evaluation long enough (2 x 40 episodes, seconds) for the banner to be seen; the test waits for all of it
    args[args.index("--eval-every") + 1], args[args.index("--eval-episodes") + 1] = "2", "40"
    run = PersonRun(xvfb.display, out, args)
    run.find_window()
    run.press_each(["Return", "Return"])  # the evaluation at step 2 starts
    deadline = time.monotonic() + 120
    while not evaluating_banner(screenshot(xvfb.display, run.window, "evaluating", tmp_path)):
        if time.monotonic() > deadline or run.proc.poll() is not None:
            run.stop()
            raise AssertionError(f"no EVALUATING banner in the window (rc {run.proc.returncode}): {run.stderr}")
        time.sleep(0.1)
    run.key("Left")  # dropped: the person is not being asked
    run.key("Escape")  # held: the run stops at the next step, after the evaluation
    assert run.wait() == 0, run.stderr
    summary = run.summary()
    assert (summary["stopped_by"], summary["total_steps"]) == ("human", 2)
    assert len(run.rows()) == 2  # Left answered no step
    with open(out / "eval.csv", newline="") as f:
        assert [(r["step"], r["split"]) for r in csv.DictReader(f)] == [("2", "val"), ("2", "test")]  # kept whole


def _trigger(path: str, run: PersonRun, server: Xvfb) -> None:
    if path in ("SIGINT", "SIGTERM"):
        run.signal(getattr(signal, path))
    elif path == "Esc":
        run.key("Escape")
    elif path == "close button":
        client = XClient(server.display)
        client.close_button(run.window)
        client.close()
    elif path == "window destroyed":
        client = XClient(server.display)
        client.destroy(run.window)
        client.close()
    elif path == "window killed":
        xdotool(server.display, "windowkill", str(run.window))
    else:  # display lost
        server.stop()


# (path, how it is made, exit code, stopped_by); the signals arrive while the window waits for a key (a stop raised
# by the handler and swallowed by the render's except once hung the run here: request_stop ends the wait now)
EXIT_PATHS = [
    ("SIGINT", "Ctrl-C in the terminal (SIGINT)", 130, "SIGINT"),
    ("SIGTERM", "kill (SIGTERM)", 143, "SIGTERM"),
    ("Esc", "the Esc key in the window (XTEST)", 0, "human"),
    ("close button", "WM_DELETE_WINDOW, as a window manager sends it", 0, "window_closed"),
    ("window destroyed", "XDestroyWindow by another client", 1, "window_destroyed"),
    ("window killed", "xdotool windowkill (XKillClient)", 1, "display_lost"),
    ("display lost", "the X server killed", 1, "display_lost"),
]


@pytest.mark.parametrize(("path", "how", "rc", "stopped_by"), EXIT_PATHS, ids=[p[0] for p in EXIT_PATHS])
def test_every_exit_of_a_persons_run_checkpoints_the_current_step_and_resume_continues(xvfb, tmp_path, path, how,
                                                                                         rc, stopped_by):
    out, keys = tmp_path / "run", ["Up", "Return", "Left", "t", "Return", "Right"]
    run = PersonRun(xvfb.display, out, minigrid_args(out, len(keys)))
    run.find_window()
    run.press_each(keys[:3])
    _trigger(path, run, xvfb)
    assert run.wait() == rc, run.stderr
    summary = run.summary()
    assert (summary["stopped_by"], summary["total_steps"]) == (stopped_by, 3)
    assert (out / "checkpoint.pt").exists()
    assert len(run.stderr.strip().splitlines()) == 1, run.stderr  # one line: how it stopped, how to resume
    assert f"resume with: pvp-hitl train --resume {out}" in run.stderr

    server = xvfb if xvfb.proc.poll() is None else Xvfb()
    try:
        again = PersonRun(server.display, out, ["train", "--resume", str(out), "--no-progress"])
        again.find_window()
        rows = again.press_each(keys[3:], start=3)
        assert again.wait() == 0, again.stderr
    finally:
        if server is not xvfb:
            server.stop()
    check_minigrid_rows(rows, keys)
    assert again.summary()["total_steps"] == len(keys) and again.summary()["stopped_by"] is None
    EXIT_ROWS.append({"order": [p[0] for p in EXIT_PATHS].index(path), "path": path, "how": how, "rc": rc,
                      "checkpoint": f"step {summary['total_steps']} (the current step)",
                      "stopped_by": f"`{stopped_by}`", "resume": f"continues: steps 3-{len(keys) - 1} logged once, "
                      "rc 0"})


_NO_WINDOW = """
import sys
from human_models.devices import window
window.VERIFY_SECONDS = 0.5
window.pygame.event.peek = lambda *a, **k: False  # the server never maps the window nor sends an event
from pvp_hitl.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_window_that_never_appears_is_one_line_and_exit_2_before_any_step(xvfb, tmp_path):
    out = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k != "SDL_VIDEODRIVER"}
    env.update(DISPLAY=xvfb.display, SDL_AUDIODRIVER="dummy", PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", _NO_WINDOW, *minigrid_args(out, 10)], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "pvp-hitl train: error: keyboard human: the window did not appear" in proc.stderr
    assert not (out / "steps.csv").exists()
