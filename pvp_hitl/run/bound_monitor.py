"""The bound watched while a run trains: ``run.monitor_bound`` (``pvp-hitl train --monitor-bound``; docs/design.md,
"The bound" and "Stopping a run").

Each finished episode's steps go to :class:`analysis.monitor.BoundMonitor`, the anytime-valid tests of
``pvp-hitl bound`` run one episode at a time: horizon = the task's time limit (``max_episode_steps``), γ =
``learner.gamma``, κ and ε = the human's, confidence :data:`CONFIDENCE` (``pvp-hitl bound``'s default). After
each episode one row of :data:`COLUMNS` goes to ``bound_monitor.csv`` in the run directory, flushed at once: the
run's episode number, the steps taken when it ended, the episodes the monitor has seen, the tight verdict, its
margin with the pair of one-sided bounds, the episode count those bounds were searched at (``bounds_at``), the
episode the verdict was decided at, and the two per-step verdicts. Because the tests are confidence sequences,
looking after every episode keeps each false alarm at most α = 1 − 0.99. The verdict is streamed (its cost per
episode does not grow); the bounds' search is a pass over the whole history per search point, so it runs after
each of the first :data:`EVERY` episodes, then once the episodes have grown by :data:`GROWTH` (and when the
verdict is decided): bounds of an earlier episode count are valid later too (they only tighten), so a row's
bounds are the last ones searched, and never wrong.

``"stop"`` also stops the run when the tight verdict *becomes* ``violated``: the trainer ends it as a stop
signal does at an episode end (no final evaluation; ``weights.pt``, the final checkpoint and ``summary.json``
with ``stopped_by`` = :data:`STOPPED_BY`). A decided verdict never changes, so a resumed run goes on to its
steps (it was stopped once). ``--resume`` rebuilds the monitor from the finished episodes of ``steps.csv``
(after its truncation to the checkpoint) and continues the file: its rows after the checkpoint are cut, and a
file that does not hold the rebuilt episodes (deleted, rows lost, or a last verdict the rebuilt monitor
does not reach) is written again from ``steps.csv``; an edit to an earlier row's numbers is not looked for.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import pandas as pd

from analysis.monitor import BoundMonitor
from analysis.verdicts import VIOLATED
from pvp_hitl.config import RunConfig
from runlog.atomic import naming, write_text

FILE = "bound_monitor.csv"
STOPPED_BY = "bound_monitor"  #: summary.json's ``stopped_by`` of a run the monitor stopped
CONFIDENCE = 0.99  #: ``pvp-hitl bound``'s default
COLUMNS = ("episode", "step", "episodes", "verdict", "margin", "margin_low", "margin_high", "bounds_at",
           "decided_at", "kappa_conditional", "epsilon_in_control")
EVERY = 64  #: the margin's bounds are searched after each of the first EVERY episodes, then ...
GROWTH = 1.05  #: ... once the episodes have grown by this factor since the last search, and when decided
_FIELDS = ("t", "intervene", "violation_novice", "violation_human", "violation_behavior")


class RunMonitor:
    """The :class:`~analysis.monitor.BoundMonitor` of one run and its ``bound_monitor.csv``.

    Args:
        cfg: the run's (resolved) configuration; ``cfg.run.monitor_bound`` is "log" or "stop".
        horizon: the task's time limit in steps (None: unknown, the tests assume none).
        out: the run directory.
    """

    def __init__(self, cfg: RunConfig, horizon: int | None, out: str | Path) -> None:
        self.mode, self.path = cfg.run.monitor_bound, Path(out) / FILE
        self._args = {"gamma": cfg.learner.gamma, "kappa": cfg.human.kappa, "epsilon": cfg.human.epsilon,
                      "horizon": horizon, "confidence": CONFIDENCE}
        self.monitor = BoundMonitor(**self._args)
        self._episode: list[dict[str, Any]] = []  # the steps of the episode under way
        self._bounds: tuple[int, float, float] = (0, math.nan, math.nan)  # (episodes, low, high) of the last search
        self._file: Any = None
        self.stop = False  # the tight verdict became violated in "stop" mode: the trainer ends the run

    @classmethod
    def of(cls, cfg: RunConfig, horizon: int | None, out: str | Path) -> RunMonitor | None:
        """The run's monitor, or None with ``run.monitor_bound = "off"``."""
        return None if cfg.run.monitor_bound == "off" else cls(cfg, horizon, out)

    def open(self, resume: bool) -> None:
        """Start the file; on resume, rebuild the monitor from ``steps.csv`` (already cut to the checkpoint)."""
        if resume:
            self._rebuild()
        self._file = open(self.path, "a", newline="")  # noqa: SIM115 - closed in close()
        self._writer = csv.writer(self._file)
        if self._file.tell() == 0:
            self._write(COLUMNS)

    def record(self, rec: dict[str, Any], *, step: int, episode: int) -> None:
        """One step (the record of ``steps.csv``'s row ``step``); at an episode end the monitor takes the episode."""
        self._episode.append({"episode": episode, **{k: int(rec[k]) for k in _FIELDS}})
        if rec["terminated"] or rec["truncated"]:
            was = self.monitor.verdict
            self.monitor.update(self._episode)
            self._episode = []
            self._write(self._row(episode, step + 1, self.monitor.verdict != was))
            self.stop = self.stop or (self.mode == "stop" and was != VIOLATED and self.monitor.violated)

    def _row(self, episode: int, steps: int, decided: bool) -> list[Any]:
        """The file's row after ``episode``; the bounds are searched on the schedule of :data:`EVERY`."""
        n = self.monitor.episodes
        if n <= EVERY or n >= GROWTH * self._bounds[0] or decided:
            margin = self.monitor.test("tight").margin
            self._bounds = (n, margin.low, margin.high)
        tight, v = self.monitor.test("tight", bounds=False), self.monitor.verdicts
        return [episode, steps, n, tight.verdict, *(_num(x) for x in (tight.margin.value, *self._bounds[1:])),
                self._bounds[0], "" if tight.decided_at is None else tight.decided_at, v["kappa_conditional"],
                v["epsilon_in_control"]]

    def _write(self, row: Any) -> None:
        with naming(self.path):
            self._writer.writerow(row)
            self._file.flush()

    def _rebuild(self) -> None:
        """Feed the finished episodes of ``steps.csv``; keep the file's rows up to them, or write it again."""
        episodes = finished_episodes(self.path.with_name("steps.csv"))
        if episodes:
            self.monitor.update(pd.concat([g for _, g in episodes]))
        ends = [int(g["step"].iloc[-1]) + 1 for _, g in episodes]
        kept = [r for r in _rows(self.path) if int(r[1]) <= (ends[-1] if ends else 0)]
        if [int(r[1]) for r in kept] != ends or (kept and kept[-1][3] != self.monitor.verdict):
            kept = self._replay(episodes)  # a file that lost or changed rows: written again from steps.csv
        elif kept:  # the schedule of the bounds goes on from the last row's
            self._bounds = (int(kept[-1][7]), *(float(x) if x else math.nan for x in kept[-1][5:7]))
        text = io.StringIO()
        csv.writer(text).writerows([COLUMNS, *kept])
        write_text(self.path, text.getvalue())

    def _replay(self, episodes: list[tuple[int, pd.DataFrame]]) -> list[list[Any]]:
        """The rows of ``episodes`` fed one at a time to a fresh monitor (which then replaces the rebuilt one,
        its equal: chunking never changes a betting test)."""
        self.monitor, self._bounds = BoundMonitor(**self._args), (0, math.nan, math.nan)
        rows = []
        for number, g in episodes:
            was = self.monitor.verdict
            self.monitor.update(g)
            rows.append(self._row(number, int(g["step"].iloc[-1]) + 1, self.monitor.verdict != was))
        return rows

    def close(self) -> None:
        if self._file is not None and not self._file.closed:
            self._file.close()

    def summary(self) -> dict[str, Any]:
        """``summary.json``'s ``bound_monitor``: the mode, the tests' settings, verdicts and decided episodes."""
        return {"mode": self.mode, **self._args, **self.monitor.to_dict(), "file": FILE}


def finished_episodes(steps_csv: Path) -> list[tuple[int, pd.DataFrame]]:
    """The episodes of a step log that ended (terminated or truncated), in order, with their number: an episode a
    stop cut and the run abandoned is left out, as the monitor never saw it."""
    if not steps_csv.exists():
        return []
    df = pd.read_csv(steps_csv, usecols=["step", "episode", *_FIELDS, "terminated", "truncated"])
    out = []
    for number, g in df.groupby("episode", sort=False):
        if bool(g["terminated"].iloc[-1]) or bool(g["truncated"].iloc[-1]):
            out.append((int(number), g))
    return out


def _rows(path: Path) -> list[list[str]]:
    """The rows of a ``bound_monitor.csv`` (none for a missing or unreadable file)."""
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(f) if r]
        if not rows or tuple(rows[0]) != COLUMNS or any(len(r) != len(COLUMNS) or not (r[1] + r[7]).isdigit()
                                                         for r in rows[1:]):
            return []
    except (OSError, UnicodeDecodeError, csv.Error):
        return []
    return rows[1:]


def _num(x: float) -> float | str:
    return x if math.isfinite(x) else ""


def stop_reason(monitor: RunMonitor | None) -> str | None:
    """:data:`STOPPED_BY` when ``monitor`` asks the run to stop, else None."""
    return STOPPED_BY if monitor is not None and monitor.stop else None


__all__ = ["COLUMNS", "CONFIDENCE", "FILE", "STOPPED_BY", "RunMonitor", "finished_episodes", "stop_reason"]
