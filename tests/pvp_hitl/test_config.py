"""RunConfig: the documented defaults (appendix F), TOML in and out, and the validation of what is read."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import pytest
import tomli_w

from pvp_hitl.config import EvalConfig, HumanConfig, LearnerConfig, RunConfig, RunOptions

# The values LearnerConfig's docstring gives (appendix F); None = resolved per task kind later.
APPENDIX_F = {
    "gamma": 0.99, "tau": 0.005, "q_value_bound": 1.0, "pv_coefficient": 1.0, "policy_delay": 2,
    "target_policy_noise": 0.2, "target_noise_clip": 0.5, "exploration_noise": 0.1,
    "exploration_schedule": "appendix", "exploration_fraction": None, "exploration_initial_eps": None,
    "exploration_final_eps": None, "hidden": [256, 256],
    "lr": None, "batch_size": None, "learning_starts": None, "gradient_steps": None,
    "stop_td_at_takeover_start": None, "bc_demo_steps": None, "bc_epochs": None,
}


def test_learner_defaults_are_the_documented_appendix_f_values():
    cfg = LearnerConfig()
    for name, value in APPENDIX_F.items():
        got = getattr(cfg, name)
        assert got == value and type(got) is type(value), name
    assert LearnerConfig().hidden is not cfg.hidden  # a fresh list per instance


def test_run_config_defaults_nest_the_default_tables():
    cfg = RunConfig()
    assert (cfg.human, cfg.learner, cfg.eval, cfg.run) == (HumanConfig(), LearnerConfig(), EvalConfig(), RunOptions())
    assert cfg.algo == "pvp" and cfg.human.kind == "simulated"
    assert (cfg.human.epsilon, cfg.human.kappa, cfg.human.delay, cfg.human.release_after) == (0.0, 0.0, 0, 1)


def _custom() -> RunConfig:
    """A config with a non-default value in every table, including fields that default to None."""
    return RunConfig(
        task="highway", algo="pvp-no-bb", steps=123, seed=7,
        human=HumanConfig(kind="simulated", epsilon=0.25, kappa=0.5, delay=2, release_after=3, profile="gamepad"),
        learner=LearnerConfig(gamma=0.9, lr=3e-4, batch_size=64, learning_starts=10, gradient_steps=2,
                              stop_td_at_takeover_start=False, hidden=[64, 32], haco_cost="cosine", bc_epochs=5),
        eval=EvalConfig(every=50, episodes=3),
        run=RunOptions(checkpoint_every=40, tensorboard=True, progress=False),
    )


@pytest.mark.parametrize("make", [RunConfig, _custom], ids=["defaults", "custom"])
def test_toml_save_load_round_trip(tmp_path, make):
    cfg = make()
    path = tmp_path / "config.toml"
    cfg.save(path)
    loaded = RunConfig.load(path)
    assert loaded == cfg
    assert RunConfig.from_dict(cfg.to_dict()) == cfg
    data = tomllib.loads(path.read_text())
    assert {"task", "algo", "steps", "seed"} <= set(data)
    assert all(isinstance(data[t], dict) for t in ("human", "learner", "eval", "run"))
    loaded.save(tmp_path / "again.toml")
    assert (tmp_path / "again.toml").read_text() == path.read_text()


def test_to_dict_drops_none_fields_at_every_level():
    d = RunConfig().to_dict()

    def walk(x, where=""):
        for k, v in x.items():
            assert v is not None, where + k
            if isinstance(v, dict):
                walk(v, f"{where}{k}.")

    walk(d)
    assert "lr" not in d["learner"] and "haco_cost" not in d["learner"] and "gamma" in d["learner"]
    custom = _custom().to_dict()
    assert custom["learner"]["lr"] == 3e-4 and custom["learner"]["stop_td_at_takeover_start"] is False
    assert dataclasses.asdict(RunConfig())["learner"]["lr"] is None  # dropped by to_dict only


@pytest.mark.parametrize("data, key", [
    ({"stepz": 1}, "stepz"),
    ({"learner": {"gama": 0.9}}, "learner.gama"),
    ({"human": {"epsilonn": 0.1}}, "human.epsilonn"),
    ({"eval": {"every": 5, "episodez": 2}}, "eval.episodez"),
    ({"run": {"progres": False}}, "run.progres"),
])
def test_unknown_keys_are_refused_with_their_dotted_name(data, key):
    with pytest.raises(ValueError, match="unknown") as err:
        RunConfig.from_dict(data)
    assert key in str(err.value)


def test_several_unknown_keys_are_all_listed():
    with pytest.raises(ValueError) as err:
        RunConfig.from_dict({"learner": {"zeta": 1, "alpha": 2, "gamma": 0.9}})
    msg = str(err.value)
    assert "learner.alpha" in msg and "learner.zeta" in msg
    assert "known in [learner]: gamma, tau, lr" in msg  # the table's known keys are listed too


def test_bad_keys_of_several_tables_are_one_message_with_the_closest_known_keys():
    with pytest.raises(ValueError) as err:
        RunConfig.from_dict({"stepz": 5, "learner": {"lrr": 1e-3}, "human": {"epsilonn": 0.1, "zzz": 1}})
    msg = str(err.value)
    assert msg.startswith("unknown config key(s): stepz (did you mean steps?), learner.lrr (did you mean "
                          "learner.lr?), human.epsilonn (did you mean human.epsilon?), human.zzz;")
    assert "known at the top: task" in msg and "known in [learner]:" in msg and "known in [human]:" in msg


@pytest.mark.parametrize("data, key, value", [
    ({"steps": "100"}, "steps", "100"),
    ({"task": 5}, "task", 5),
    ({"steps": 10.0}, "steps", 10.0),  # a float is not an int
    ({"learner": {"gamma": "0.9"}}, "learner.gamma", "0.9"),
    ({"learner": {"hidden": 256}}, "learner.hidden", 256),
    ({"learner": {"policy_delay": 2.5}}, "learner.policy_delay", 2.5),
    ({"eval": {"episodes": "20"}}, "eval.episodes", "20"),
    ({"run": {"tensorboard": "yes"}}, "run.tensorboard", "yes"),
    ({"run": {"progress": 1}}, "run.progress", 1),  # an int is not a bool
    ({"human": {"kind": 3}}, "human.kind", 3),
])
def test_wrong_types_are_refused_naming_the_key_and_the_value(data, key, value):
    with pytest.raises(ValueError) as err:
        RunConfig.from_dict(data)
    msg = str(err.value)
    assert key in msg and repr(value) in msg, msg


@pytest.mark.parametrize("data, key", [
    ({"steps": True}, "steps"),
    ({"seed": False}, "seed"),
    ({"eval": {"every": True}}, "eval.every"),
    ({"learner": {"policy_delay": True}}, "learner.policy_delay"),
    ({"learner": {"gamma": True}}, "learner.gamma"),  # nor for floats
    ({"run": {"checkpoint_every": False}}, "run.checkpoint_every"),
])
def test_bools_are_refused_for_numbers(data, key):
    with pytest.raises(ValueError) as err:
        RunConfig.from_dict(data)
    assert key in str(err.value)


def test_ints_are_accepted_for_floats(tmp_path):
    cfg = RunConfig.from_dict({"learner": {"gamma": 1, "q_value_bound": 2, "tau": 0}, "human": {"epsilon": 0}})
    assert (cfg.learner.gamma, cfg.learner.q_value_bound, cfg.learner.tau, cfg.human.epsilon) == (1, 2, 0, 0)
    cfg.save(tmp_path / "c.toml")
    assert RunConfig.load(tmp_path / "c.toml") == cfg


def test_unreadable_config_files_raise_value_error_naming_the_path(tmp_path):
    with pytest.raises(ValueError, match="missing.toml"):
        RunConfig.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("steps = = 3\n")
    with pytest.raises(ValueError, match="bad.toml"):
        RunConfig.load(bad)


def test_a_config_that_is_not_utf8_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "config.toml"
    path.write_bytes(b'task = "minigrid-empty"\n# caf\xe9\n')
    with pytest.raises(ValueError, match=rf"cannot read config {path}: 'utf-8' codec can't decode byte 0xe9"):
        RunConfig.load(path)


@pytest.mark.parametrize("field, value", [
    ("lr", "fast"), ("batch_size", 1.5), ("stop_td_at_takeover_start", 3), ("haco_cost", 1),
])
def test_wrong_types_of_fields_defaulting_to_none_are_refused(field, value):
    with pytest.raises(ValueError) as err:
        RunConfig.from_dict({"learner": {field: value}})
    assert f"learner.{field}" in str(err.value)


@pytest.mark.parametrize("hidden", [["256"], [64.5, 64]])
def test_hidden_sizes_must_be_integers(hidden):
    with pytest.raises(ValueError, match="learner.hidden"):
        RunConfig.from_dict({"learner": {"hidden": hidden}})


@pytest.mark.parametrize("value", [5, "x"])  # used to raise TypeError / report "unknown key human.x"
def test_a_table_key_given_a_plain_value_is_refused_naming_the_table(value):
    with pytest.raises(ValueError) as err:
        RunConfig.from_dict({"human": value})
    assert "human" in str(err.value) and repr(value) in str(err.value)


def test_a_config_file_with_a_bad_key_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "run" / "config.toml"
    path.parent.mkdir()
    path.write_text('task = "minigrid-empty"\n[learner]\nhidden = "wide"\n')
    with pytest.raises(ValueError, match=rf"config {path}: config key learner.hidden must be list\[int\]"):
        RunConfig.load(path)


def test_a_saved_run_config_without_a_newer_key_keeps_the_value_it_ran_with(tmp_path):
    """A run's config.toml from before ``learner.adam`` existed ran the flat kernel: reading it back as the
    run's own config (resume, checkpoint checks) says so, while a user's config without it gets the default."""
    old = RunConfig().to_dict()
    del old["learner"]["adam"]
    assert RunConfig.from_dict(old).learner.adam == "fused"
    assert RunConfig.from_dict(old, saved=True).learner.adam == "flat"
    path = tmp_path / "config.toml"
    path.write_text(tomli_w.dumps(old))
    assert RunConfig.load(path, saved=True).learner.adam == "flat"
    assert RunConfig.load(path).learner.adam == "fused"
    new = RunConfig().to_dict()
    new["learner"]["adam"] = "fused"
    assert RunConfig.from_dict(new, saved=True).learner.adam == "fused"  # written by today's code: as written


def test_every_committed_config_toml_loads_as_it_did_on_712bb34():
    """tests/fixtures/make_ids_and_configs.py loaded them with the code of 712bb34 (before the human was
    declared once): the same tables, values and types."""
    root = Path(__file__).resolve().parents[2]
    before = json.loads((root / "tests" / "fixtures" / "ids_and_configs_712bb34.json").read_text())["configs"]
    assert len(before) >= 60
    for path, config in before.items():  # as the run's own config: learner.adam came later, and they ran "flat"
        config = {**config, "learner": {**config["learner"], "adam": "flat"},  # keys added since, at what
                  "run": {**config["run"], "monitor_bound": "off"}}  # the run ran with
        loaded = RunConfig.load(root / path, saved=True).to_dict()
        assert json.dumps(loaded, sort_keys=True) == json.dumps(config, sort_keys=True)
