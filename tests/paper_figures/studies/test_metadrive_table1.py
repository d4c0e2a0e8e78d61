"""The MetaDrive Table 1 study's plan (paper_figures/studies/metadrive_table1.py): every run's config names its
protocol, and the ablation of the authors' human runs PVP under each part alone."""

from paper_figures.studies.metadrive_table1 import ABLATION, PROTOCOLS, STAGES, protocol_of, stage_spec
from pvp_hitl.sweeps.spec import expand


def test_every_planned_run_is_read_back_as_the_protocol_its_stage_asked_for():
    for stage, (_, _, protocols) in enumerate(STAGES):
        got = {protocol_of(r.config) for r in expand(stage_spec(stage))}
        assert got == (set(protocols) or {"none"}), stage


def test_a_protocol_is_its_three_keys_and_an_unknown_combination_is_other():
    config = {"algo": "pvp", "task_options": {"teacher": "ppo"},
              "human": {"takeover_rule": "density", "action_noise": "teacher"}}
    assert protocol_of(config) == "authors"
    assert protocol_of({"algo": "pvp"}) == "idm-guard"  # the framework's defaults
    assert protocol_of({**config, "human": {"takeover_rule": "density"}}) == "ppo-density"
    assert protocol_of({**config, "task_options": {"teacher": "idm-guard"}}) == "other"
    assert protocol_of({**config, "algo": "td3"}) == "none"


def test_the_ablation_changes_one_part_of_the_authors_human_at_a_time_for_pvp_at_two_seeds():
    authors = PROTOCOLS["authors"]
    base = PROTOCOLS["ppo-oracle"]
    assert sum(base[k] != authors[k] for k in authors) == 2  # the teacher is the authors'; rule and actions ours
    for name in ("ppo-density", "ppo-sampled"):
        changed = [k for k in base if PROTOCOLS[name][k] != base[k]]
        assert len(changed) == 1 and PROTOCOLS[name][changed[0]] == authors[changed[0]], name
    runs = [(algo, s, p) for algos, seeds, ps in STAGES for p in ps if p in ABLATION for s in seeds for algo in algos]
    assert sorted(runs) == sorted([*(("pvp", s, p) for p in ABLATION for s in (0, 1)), ("pvp", 2, "ppo-oracle")])
