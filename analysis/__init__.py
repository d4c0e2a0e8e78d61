"""Analysis of pvp-hitl run logs: estimators of S, psi, kappa, epsilon, the PVP bound, metrics, plots.

Reads run directories (``config.toml``, ``steps.csv``, ``eval.csv``, ``summary.json``) or plain
pandas DataFrames; never imports torch or :mod:`pvp_hitl`.

* :mod:`analysis.runs`       -- :func:`load_run` and log validation
* :mod:`analysis.estimators` -- weighted estimators and their intervals
* :mod:`analysis.bound`      -- :func:`check` -> :class:`BoundReport`
* :mod:`analysis.betting`    -- anytime-valid one-sided tests and confidence sequences of a bounded mean
* :mod:`analysis.verdicts`   -- the episode-level tests: ``tight`` (the verdict), its parts, ``stated``
* :mod:`analysis.conditional` -- the per-step tests of the human's conditional miss and error rates
* :mod:`analysis.monitor`    -- :class:`BoundMonitor`: the same tests as episodes arrive
* :mod:`analysis.metrics`    -- :func:`training_metrics` (the paper's Table-1 columns)
* :mod:`analysis.seeds`      -- statistics over seeds: bootstrap intervals, IQM, comparisons, cell text
* :mod:`analysis.tables`     -- :func:`markdown` (every Markdown table) and bound reports as a frame
* :mod:`analysis.plots`      -- PNG figures (Agg canvas)
* :mod:`analysis.human_fit`  -- estimators of the simulated human's parameters from a log
* :mod:`analysis.fit_human`  -- :func:`fit_human_main` (``pvp-hitl fit-human RUN ...``)
* :mod:`analysis.cli`        -- :func:`bound_main` (``pvp-hitl bound DIR ...``)
"""

from analysis.bound import BoundReport, WeightingReport, check
from analysis.runs import Run, load_run

__all__ = ["BoundReport", "Run", "WeightingReport", "check", "load_run"]
