"""The imperfect-human study's plan (paper_figures/studies/human_study.py): the stages' sweep specs, the humans a
discrete task cannot have, and a dry run that lists run ids without running or writing anything."""

import pytest

from paper_figures.studies import human_study as hs


def test_a_highway_stage_is_one_spec_per_human_and_learner_with_its_keys_as_single_valued_axes():
    specs = dict(hs.stage_specs("highway", 0))
    assert list(specs) == [label for h in hs.HUMANS for label in (h, f"{h} (pvp)")]
    axes = specs["lapse20-kappa0.3 (pvp)"]["axes"]
    assert axes == {"human.kappa": [0.3], "human.lapse_length": [20], "seed": [0], "algo": ["pvp"]}
    assert specs["perfect"]["axes"] == {"seed": [0], "algo": ["hg-dagger"]}
    assert all(s["batch"] == 1 and s["base"]["task"] == "highway" for s in specs.values())


def test_highway_value_learners_run_in_fp32_on_every_cpu_and_the_imitation_ones_keep_their_run_ids():
    from pvp_hitl.sweeps.spec import expand

    specs = dict(hs.stage_specs("highway", 0))
    assert specs["perfect (pvp)"]["base"]["learner"] == {"precision": "fp32"}
    assert "learner" not in specs["perfect"]["base"]
    pvp, hg = expand(specs["eps0.3 (pvp)"])[0], expand(specs["eps0.3"])[0]
    assert pvp.config["learner"]["precision"] == "fp32" and pvp.id == "pvp-highway-eps0.3-s0-7c60f133"
    assert hg.id == "hg-dagger-highway-eps0.3-s0-22a0aa0c"  # the committed run, unchanged
    haco = dict(hs.stage_specs("highway", 3))["perfect (haco)"]
    assert expand(haco)[0].config["learner"]["precision"] == "fp32"


def test_the_reference_stage_is_one_no_human_td3_spec_in_fp32():
    td3 = [k for k, (algos, *_) in enumerate(hs.STUDIES["highway"]["stages"]) if algos == ["td3"]] == [6]
    base = {**hs.STUDIES["highway"]["base"], "learner": {"precision": "fp32"}}
    assert td3 and hs.stage_specs("highway", 6) == [("none", {"base": base, "axes": {"seed": [0], "algo": ["td3"]}})]


def test_minigrid_has_no_continuous_only_humans_iwr_beside_every_human_and_bc_beside_the_perfect_and_eps_ones():
    first = dict(hs.stage_specs("minigrid", 0))
    humans = [h for h in first if "(" not in h]
    assert not set(humans) & set(hs.CONTINUOUS_ONLY) and len(humans) == len(set(hs.HUMANS) - set(hs.CONTINUOUS_ONLY))
    second = dict(hs.stage_specs("minigrid", 1))
    assert {label: s["axes"]["algo"] for label, s in second.items()} == {
        **{f"{h} (iwr)": ["iwr"] for h in humans}, "perfect (bc)": ["bc"], "eps0.3 (bc)": ["bc"]}
    assert all(s["batch"] == 5 and s["axes"]["seed"] == [0, 1, 2, 3, 4] for s in second.values())


def test_minigrid_imitation_learners_take_500_passes_over_their_data_and_pvp_keeps_its_run_ids():
    first = dict(hs.stage_specs("minigrid", 0))
    assert first["perfect"]["axes"]["algo"] == ["pvp"] and "learner" not in first["perfect"]["base"]
    assert first["perfect (hg-dagger)"]["base"]["learner"] == {"round_epochs": 500}
    assert dict(hs.stage_specs("minigrid", 1))["perfect (bc)"]["base"]["learner"] == {"bc_epochs": 500}
    from pvp_hitl.sweeps.spec import expand

    assert expand(first["perfect"])[0].id == "pvp-minigrid-fourroom-s0-7d1c9310"  # the runs already made


def test_the_second_values_stages_come_last_with_pvp_hg_dagger_and_iwr_and_minigrid_keeps_its_discrete_ones():
    last = len(hs.STUDIES["highway"]["stages"]) - 1
    specs = dict(hs.stage_specs("highway", last))
    assert list(specs) == [label for h in hs.SECOND for label in (h, f"{h} (pvp)")]
    assert specs["delay6"]["axes"] == {"human.delay": [6], "seed": [2], "algo": ["hg-dagger", "iwr"]}
    assert specs["delay6 (pvp)"]["axes"] == {"human.delay": [6], "seed": [2], "algo": ["pvp"]}
    grid = dict(hs.stage_specs("minigrid", len(hs.STUDIES["minigrid"]["stages"]) - 1))
    assert [h for h in grid if "(" not in h] == [h for h in hs.SECOND if h != "sigma0.6"]
    assert grid["kappa0.8"]["axes"]["seed"] == [0, 1, 2, 3, 4] and grid["kappa0.8"]["batch"] == 5


def test_all_specs_is_every_stage_of_the_studies_asked_for():
    n_highway = sum(len(hs.stage_specs("highway", k)) for k in range(len(hs.STUDIES["highway"]["stages"])))
    # per human: stages 0-2 and the second values two specs each (PVP in fp32 apart), stages 3-5 two (IWR, HACO)
    assert len(hs.all_specs(["highway"])) == n_highway == 6 * 2 * len(hs.HUMANS) + 1 + 3 * 2 * len(hs.SECOND)
    assert len(hs.all_specs()) == n_highway + len(hs.all_specs(["minigrid"]))


def test_a_dry_run_prints_each_stage_and_humans_run_ids_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "study"
    assert hs.main(["minigrid", "--out", str(out), "--stages", "1", "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split(":")[0] for ln in lines][:3] == ["stage 1, human perfect (iwr)", "stage 1, human perfect (bc)",
                                                      "stage 1, human eps0.3 (iwr)"]
    assert all(len(ln.split(": ")[1].split()) == 5 for ln in lines)  # one learner x 5 seeds
    assert not out.exists()


def test_status_counts_each_stages_runs_from_the_index_and_a_started_runs_logged_steps(tmp_path, capsys):
    from pvp_hitl.sweeps.index import Index
    from pvp_hitl.sweeps.spec import expand

    out = tmp_path / "study"
    (out / "runs").mkdir(parents=True)
    spec = dict(hs.stage_specs("minigrid", 1))["perfect (iwr)"]  # iwr x 5 seeds
    runs = expand(spec)
    index = Index(out / "index.sqlite")
    index.add(runs[:4], spec)  # the other 6 never reached the index: not started
    index.update(runs[0].id, status="done")
    index.update(runs[1].id, status="failed")
    index.update(runs[2].id, status="running")
    for run, steps in ((runs[2], 120), (runs[3], 40)):  # runs[3] pending with steps: a stopped run
        (out / "runs" / run.id).mkdir()
        (out / "runs" / run.id / "steps.csv").write_text("step,episode\n" + "".join(f"{k},0\n" for k in range(steps)))
    index.close()
    assert hs.main(["minigrid", "--out", str(out), "--stages", "1", "--status"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == ("stage 1, human perfect (iwr): 1 done, 1 failed, 1 started (steps 120/2000), 1 stopped (steps "
                     "40/2000), 1 not started")
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted([runs[2].id, runs[3].id])  # nothing run


def test_a_stage_another_driver_holds_is_recorded_as_not_started_and_runs_nothing(tmp_path):
    from pvp_hitl.sweeps import driver

    out = tmp_path / "study"
    (out / "runs").mkdir(parents=True)
    first = driver._lock(out)  # a study still running on this directory
    try:
        with pytest.raises(RuntimeError, match="another sweep driver"):
            hs.main(["minigrid", "--out", str(out), "--stages", "1"])
    finally:
        first.release()
    lines = (out / "README.txt").read_text().splitlines()
    assert len(lines) == 2 and "stage 1, human perfect (iwr): 5 runs" in lines[0]
    assert "stage 1, human perfect (iwr): not started (another sweep driver is running on" in lines[1]
    assert not list((out / "runs").iterdir())


def test_algos_keeps_a_stages_runs_of_those_learners_with_the_full_stages_run_ids():
    from pvp_hitl.sweeps.spec import expand

    full = {r.id for _, spec in hs.stage_specs("highway", 4) for r in expand(spec)}
    iwr = {r.id for _, spec in hs.stage_specs("highway", 4, ["iwr"]) for r in expand(spec)}
    assert len(iwr) == len(hs.HUMANS) and all(i.startswith("iwr-") for i in iwr) and iwr < full
    assert hs.stage_specs("highway", 6, ["iwr"]) == []  # the TD3 stage has no IWR run
    grid = {r.id for _, spec in hs.stage_specs("minigrid", 1, ["bc"]) for r in expand(spec)}
    assert grid == {r.id for label, spec in hs.stage_specs("minigrid", 1) if "(bc)" in label for r in expand(spec)}


def test_algos_naming_a_learner_outside_the_study_is_refused_with_its_name(tmp_path, capsys):
    with pytest.raises(SystemExit):
        hs.main(["highway", "--out", str(tmp_path / "s"), "--algos", "iwr", "haco-typo", "--dry-run"])
    assert "--algos haco-typo: not a learner of the highway study" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
