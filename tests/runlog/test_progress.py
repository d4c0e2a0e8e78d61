"""runlog/progress.py: a bar on a terminal, whole lines off it, nothing when disabled (issue 34)."""

import io
import subprocess
import sys

from tqdm import tqdm

from runlog.progress import LineProgress, progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_off_a_terminal_progress_is_whole_lines_never_carriage_returns():
    out = io.StringIO()
    bar = progress(2000, enabled=True, unit="step", desc="train", stream=out)
    assert isinstance(bar, LineProgress)
    for _ in range(2000):
        bar.update(1)
    bar.set_postfix(takeover="0.12")
    bar.close()
    bar.close()  # closing twice writes nothing more
    text = out.getvalue()
    assert "\r" not in text and text.endswith("\n")
    assert text.splitlines() == [text.splitlines()[0]]  # within the 30 s interval: the closing line only
    assert text.startswith("train: 2000/2000 steps (100 %)") and "takeover=0.12" in text


def test_a_line_is_written_each_time_the_interval_has_passed():
    out = io.StringIO()
    bar = LineProgress(5, unit="run", desc="sweep", every=0.0, stream=out)
    for _ in range(5):
        bar.update(1)
    assert [line.split(",")[0] for line in out.getvalue().splitlines()] == [f"sweep: {i}/5 runs ({20 * i} %)"
                                                                           for i in range(1, 6)]


def test_the_sweep_drivers_calls_work_off_a_terminal():
    """The sweep driver sets a postfix with tqdm's ``refresh=`` keyword and calls ``refresh()`` on every poll."""
    out = io.StringIO()
    bar = LineProgress(4, unit="run", desc="sweep", every=3600.0, stream=out)
    for _ in range(100):
        bar.set_postfix(done=1, failed=0, running=1, refresh=False)
        bar.refresh()
    assert out.getvalue() == ""  # within the interval: nothing
    bar.update(3)
    bar.close()
    assert out.getvalue() == "sweep: 3/4 runs (75 %), " + out.getvalue().split(", ", 1)[1]
    assert out.getvalue().rstrip().endswith("done=1, failed=0, running=1") and "refresh" not in out.getvalue()


def test_a_resumed_count_starts_from_initial_and_an_idle_close_says_nothing():
    out = io.StringIO()
    LineProgress(10, initial=4, stream=out).close()
    assert out.getvalue() == ""
    bar = LineProgress(10, initial=4, unit="step", stream=out, every=0.0)
    bar.update(2)
    assert out.getvalue().startswith("progress: 6/10 steps (60 %)")


def test_on_a_terminal_it_is_a_tqdm_bar_and_disabled_it_shows_nothing():
    term = Terminal()
    bar = progress(10, enabled=True, stream=term)
    assert isinstance(bar, tqdm)
    bar.update(10)
    bar.close()
    assert "\r" in term.getvalue()
    quiet = io.StringIO()
    off = progress(10, enabled=False, stream=quiet)
    off.update(10)
    off.close()
    assert quiet.getvalue() == ""


def test_a_training_piped_to_a_file_logs_a_few_lines(tmp_path):
    result = subprocess.run([sys.executable, "-m", "pvp_hitl.cli", "train", "--task", "minigrid-empty", "--steps",
                             "120", "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) <= 5  # one every 30 s and one at the end: a bar would write one per step
    assert lines[-1].startswith("train: 120/120 steps (100 %)")
