"""``pvp-hitl fit-human``: a simulated human's log recovers its own parameters, within the fit's intervals."""

from __future__ import annotations

import pytest
import tomli_w

from analysis.fit_human import fit
from analysis.runs import load_run
from pvp_hitl.cli import main as cli_main
from pvp_hitl.config import RunConfig
from pvp_hitl.envs.rollout import rollout_log


def run_dir(path, task, human, *, steps, novice="random", seed=2):
    """A run directory holding a rollout of ``human``: config.toml (its [human] table) and steps.csv."""
    path.mkdir(parents=True)
    (path / "config.toml").write_text(tomli_w.dumps({"task": task, "steps": steps,
                                                    "human": {"kind": "simulated", **human}}))
    rollout_log(task, human=human, novice=novice, steps=steps, seed=seed).to_csv(path / "steps.csv", index=False)
    return path


def fitted(tmp_path, task, human, **kw):
    return fit([load_run(run_dir(tmp_path / "run", task, human, **kw))])


def inside(result, name, value):
    est = result.intervals[name]
    return est.low <= value <= est.high


def test_delay_epsilon_and_kappa_are_recovered(tmp_path):
    r = fitted(tmp_path, "minigrid-tworoom", {"epsilon": 0.1, "kappa": 0.2, "delay": 2}, steps=6000)
    assert r.values["delay"] == 2 and "delay_end" not in r.values
    assert inside(r, "epsilon", 0.1) and inside(r, "kappa", 0.2)
    assert not {"kappa_end", "epsilon_end", "lapse_length", "action_noise"} & set(r.values)


def test_the_lapse_length_is_recovered_and_iid_misses_fit_no_lapses(tmp_path):
    r = fitted(tmp_path, "minigrid-tworoom", {"kappa": 0.3, "lapse_length": 6}, steps=6000)
    assert inside(r, "lapse_length", 6) and inside(r, "kappa", 0.3) and "kappa_end" not in r.values
    iid = fit([load_run(run_dir(tmp_path / "iid", "minigrid-tworoom", {"kappa": 0.3}, steps=6000))])
    assert "lapse_length" not in iid.values and inside(iid, "kappa", 0.3)


def test_fatigue_ramps_of_kappa_and_epsilon_are_recovered(tmp_path):
    human = {"epsilon": 0.0, "epsilon_end": 0.3, "kappa": 0.05, "kappa_end": 0.4}
    r = fitted(tmp_path, "minigrid-tworoom", human, steps=6000)
    for name, value in human.items():
        assert inside(r, name, value), (name, r.intervals[name])
    assert r.values["delay"] == 0 and "delay_end" not in r.values


def test_the_delays_fatigue_ramp_is_recovered(tmp_path):
    r = fitted(tmp_path, "minigrid-tworoom", {"delay": 1, "delay_end": 4}, steps=6000)
    assert (r.values["delay"], r.values["delay_end"]) == (1, 4)


def test_gaussian_noise_sigma_is_recovered_and_a_noiseless_human_fits_none(tmp_path):
    r = fitted(tmp_path, "highway", {"action_noise": "gaussian", "action_sigma": 0.1}, steps=300, novice="biased")
    assert r.values["action_noise"] == "gaussian" and inside(r, "action_sigma", 0.1)
    plain = fit([load_run(run_dir(tmp_path / "plain", "highway", {}, steps=300, novice="biased"))])
    assert "action_noise" not in plain.values and plain.values["no_brake"] is False


def test_no_brake_is_recovered(tmp_path):
    r = fitted(tmp_path, "highway", {"no_brake": True}, steps=300, novice="biased")
    assert r.values["no_brake"] is True


def test_the_fitted_table_is_toml_that_train_reads_and_errors_exit_2(tmp_path, capsys):
    run = run_dir(tmp_path / "run", "minigrid-tworoom", {"kappa": 0.1, "kappa_end": 0.5, "delay": 1}, steps=3000)
    assert cli_main(["fit-human", str(run), "--out", str(tmp_path / "human.toml")]) == 0
    printed = capsys.readouterr().out
    assert printed == (tmp_path / "human.toml").read_text() and "# kappa_end: " in printed
    human = RunConfig.load(tmp_path / "human.toml").human
    assert human.delay == 1 and human.kappa_end == pytest.approx(0.5, abs=0.1)
    assert cli_main(["fit-human", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "missing" in err
