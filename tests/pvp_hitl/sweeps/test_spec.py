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


ZEN4 = frozenset({"avx512f", "avx512_bf16"})  # AVX-512 bf16 without AMX, where "auto" is bf16 for the MLPs
AMX = frozenset({"avx512f", "avx512_bf16", "amx_bf16"})
MIXED = {"base": {"task": "highway", "steps": 300}, "axes": {"algo": ["pvp", "hg-dagger", "haco", "expert"]}}


def test_a_sweep_of_learners_at_auto_precision_is_split_by_precision_on_a_cpu_with_bf16_units_only():
    runs = sweep.expand(MIXED)
    assert sweep.precisions(runs, ZEN4) == {"bf16": ["haco", "pvp"], "fp32": ["hg-dagger"]}
    assert sweep.precisions(runs, AMX) == {"fp32": ["haco", "hg-dagger", "pvp"]}  # the expert trains nothing
    warning = sweep.mixed_precision_warning(runs, ZEN4)
    assert "bf16: haco, pvp; fp32: hg-dagger" in warning and 'learner.precision = "fp32"' in warning
    assert sweep.mixed_precision_warning(runs, AMX) is None


def test_a_sweep_pinned_to_one_precision_gets_no_warning_on_any_cpu():
    pinned = {**MIXED, "base": {**MIXED["base"], "learner": {"precision": "fp32"}}}
    assert sweep.mixed_precision_warning(sweep.expand(pinned), ZEN4) is None
    discrete = {"base": {"task": "minigrid-empty", "steps": 300}, "axes": {"algo": ["pvp", "hg-dagger"]}}
    assert sweep.precisions(sweep.expand(discrete), ZEN4) == {"fp32": ["hg-dagger", "pvp"]}  # DQN: fp32


def test_sweep_dry_run_prints_the_mixed_precision_warning_to_stderr(tmp_path, monkeypatch, capsys):
    from pvp_hitl.commands.sweep import sweep_main
    from pvp_hitl.learners import variants

    monkeypatch.setattr(variants, "cpu_flags", lambda: ZEN4)
    (tmp_path / "spec.toml").write_text('[base]\ntask = "highway"\nsteps = 300\n[axes]\nalgo = ["pvp", "iwr"]\n')
    assert sweep_main([str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out"), "--dry-run"]) == 0
    out, err = capsys.readouterr()
    assert len(out.split()) == 2 and "warning" in err and "bf16: pvp; fp32: iwr" in err
