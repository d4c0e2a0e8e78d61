"""Sweep specs (pvp_hitl/sweeps/spec.py): run ids stay those of 712bb34, and the human's abbreviations
come from its declaration."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from human_models.params import PARAMS
from pvp_hitl.sweeps import spec as sweep

ROOT = Path(__file__).resolve().parents[3]
BEFORE = json.loads((ROOT / "tests" / "fixtures" / "ids_and_configs_712bb34.json").read_text())


@pytest.mark.parametrize("entry", BEFORE["specs"], ids=[e["name"] for e in BEFORE["specs"]])
def test_run_ids_are_byte_identical_to_712bb34s_for_the_committed_and_test_specs(entry):
    """tests/fixtures/make_ids_and_configs.py computed them with the code of 712bb34 (before the human was
    declared once)."""
    spec = ROOT / entry["path"] if "path" in entry else entry["spec"]
    assert [run.id for run in sweep.expand(spec)] == entry["ids"]


@pytest.mark.parametrize("param", PARAMS, ids=[p.name for p in PARAMS])
def test_an_axis_on_a_human_field_is_named_in_the_id_by_the_fields_declared_abbreviation(param):
    run_id = sweep.run_id({"algo": "pvp", "task": "t", "seed": 0}, {f"human.{param.name}": 3})
    assert run_id.startswith(f"pvp-t-{param.abbrev}3-s0-")


def test_no_two_axes_share_an_abbreviation():
    assert len(set(sweep._ABBREV.values())) == len(sweep._ABBREV)
