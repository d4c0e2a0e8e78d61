"""Tables: :func:`markdown` (every Markdown table of the project) and :func:`reports_frame` (one row per
checked bound report)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.bound import BoundReport
from analysis.estimators import WEIGHTINGS
from analysis.intervals import Estimate
from analysis.verdicts import Verdict


def markdown(frame: pd.DataFrame) -> str:
    """``frame`` as a GitHub Markdown table: pandas' ``to_markdown`` (``tabulate``'s pipe format, columns padded
    to line up), without the index, each cell as ``str`` writes it (no number re-formatting), missing ones empty."""
    cells = frame.astype(object).where(frame.notna(), None)
    return cells.to_markdown(index=False, missingval="", disable_numparse=True)


def reports_frame(reports: list[BoundReport]) -> pd.DataFrame:
    """One row per report: context, ``tight_*`` / ``stated_*`` / ``kappa_conditional_*`` /
    ``epsilon_in_control_*`` verdict columns, and ``{weighting}_{field}[_low|_high]`` for every estimate."""
    rows = []
    for rep in reports:
        row: dict[str, Any] = {"source": rep.source, "name": Path(rep.source).name, "gamma": rep.gamma,
                               "epsilon": rep.epsilon, "kappa": rep.kappa, "delay": rep.delay,
                               "n_episodes": rep.n_episodes, "n_steps": rep.n_steps, "horizon": rep.horizon}
        row.update({k: v for k, v in rep.run.items() if k not in row})
        for name in ("tight", "stated"):
            v: Verdict | None = getattr(rep, name)
            row[f"{name}_verdict"] = None if v is None else v.verdict
            for end in ("value", "low", "high"):
                key = f"{name}_margin" + ("" if end == "value" else f"_{end}")
                row[key] = np.nan if v is None else getattr(v.margin, end)
        row["tight_attributed_to"] = None if rep.tight is None else rep.tight.extra["attributed_to"]
        row["tight_decided_at"] = None if rep.tight is None else rep.tight.decided_at
        for name, v in (rep.conditional or {}).items():
            row[f"{name}_verdict"], row[f"{name}_decided_at"] = v.verdict, v.decided_at
            row[f"{name}_rate"], row[f"{name}_rate_low"], row[f"{name}_rate_high"] = (
                v.extra["rate"].value, v.extra["rate"].low, v.extra["rate"].high)
        row["stated_vacuous"] = None if rep.stated is None else rep.stated.extra["vacuous"]
        for w in WEIGHTINGS:
            for key, value in rep[w].__dict__.items():
                if isinstance(value, Estimate):
                    row[f"{w}_{key}"] = value.value
                    row[f"{w}_{key}_low"] = value.low
                    row[f"{w}_{key}_high"] = value.high
                elif key not in ("weighting", "gamma"):
                    row[f"{w}_{key}"] = value
        rows.append(row)
    return pd.DataFrame(rows)
