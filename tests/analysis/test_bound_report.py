"""What analysis.bound.check returns (analysis/bound_report.py): a report indexed by weighting, its primary verdict, and
a strict-JSON dict of every number and verdict."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from analysis.bound_report import FAILED, BoundReport, WeightingReport
from analysis.intervals import Estimate
from analysis.verdicts import HOLDS, Verdict


def _block(weighting: str, s: float) -> WeightingReport:
    fields = [f.name for f in dataclasses.fields(WeightingReport)]
    values = {name: Estimate(s, s - 0.1, math.nan) for name in fields}
    return WeightingReport(**{**values, "weighting": weighting, "gamma": 0.9, "identity_error": np.float64(1e-9),
                              "kappa_identity_error": math.inf})


def _report(tight: Verdict | None) -> BoundReport:
    conditional = None if tight is None else {"kappa_conditional": tight}
    return BoundReport(source="log.csv", gamma=0.9, confidence=0.99, interval="bootstrap", epsilon=0.1, kappa=0.05,
                       delay=None, profile=None, n_episodes=3, n_steps=30, dropped_incomplete_episode=False,
                       horizon=10, horizon_source="given", tight=tight, stated=None, conditional=conditional,
                       failed={"tight": FAILED["tight"]}, effective={"kappa_eff": Estimate(0.2, 0.1, math.nan)},
                       identities={"error": np.float32(0.5)}, discounted=_block("discounted", 1.0),
                       uniform=_block("uniform", 2.0))


def test_a_report_is_indexed_by_weighting_and_refuses_any_other_name():
    report = _report(None)
    assert report["discounted"].S.value == 1.0 and report["uniform"].S.value == 2.0
    with pytest.raises(KeyError, match="effective"):
        report["effective"]


def test_the_verdict_is_the_tight_checks_or_none_without_kappa_and_epsilon():
    assert _report(None).verdict is None
    assert _report(Verdict(HOLDS, Estimate(0.1, 0.0, 0.2), 0.99)).verdict == HOLDS


def test_to_dict_is_strict_json_with_every_block_verdict_and_estimate_as_dicts():
    out = _report(Verdict(HOLDS, Estimate(0.1, 0.0, math.nan), 0.99, {"decided_at": 2})).to_dict()
    text = json.dumps(out, allow_nan=False)  # NaN and inf became None
    back = json.loads(text)
    assert back["tight"] == {"verdict": HOLDS, "margin": {"value": 0.1, "low": 0.0, "high": None},
                             "confidence": 0.99, "decided_at": 2}
    assert back["conditional"]["kappa_conditional"]["verdict"] == HOLDS
    assert back["discounted"]["S"] == {"value": 1.0, "low": 0.9, "high": None}
    assert back["discounted"]["kappa_identity_error"] is None and back["uniform"]["weighting"] == "uniform"
    assert back["effective"]["kappa_eff"] == {"value": 0.2, "low": 0.1, "high": None}
    assert back["identities"] == {"error": 0.5} and back["stated"] is None
    assert back["note"].startswith("Verdict = 'tight'") and "clopper_pearson" in back["intervals"]
