"""pvp_hitl/validation.py: every config field's meaning is checked, in train, resume, sweeps and
``sweep --dry-run`` (issue 28: values that trained silently wrong, tracebacks instead of one line)."""

import subprocess
import sys

import pytest
import torch

from pvp_hitl.cli import main as cli_main
from pvp_hitl.config import RunConfig
from pvp_hitl.run.trainer import resume, train
from pvp_hitl.validation import validate_config


def _cfg(**tables) -> RunConfig:
    data = {"task": "minigrid-empty", "algo": "pvp", "steps": 200, "seed": 0,
            "learner": {"batch_size": 32, "learning_starts": 20, "gradient_steps": 1},
            "eval": {"every": 0, "episodes": 1}, "run": {"checkpoint_every": 100, "progress": False}}
    for key, value in tables.items():
        data[key] = {**data.get(key, {}), **value} if isinstance(value, dict) else value
    return RunConfig.from_dict(data)


# (overrides, the message's decisive part): each trained silently wrong, or was accepted, on c5f2a0f
REFUSED = [
    ({"learner": {"max_grad_norm": -1.0}}, "max_grad_norm must be > 0 (leave it out for no clipping), got -1.0"),
    ({"learner": {"max_grad_norm": 0}}, "learner.max_grad_norm must be > 0"),
    ({"learner": {"batch_size": 10**12}}, "learner.batch_size must be <= 200 (the replay capacity"),
    ({"learner": {"batch_size": 64, "buffer_size": 50}}, "learner.batch_size must be <= 50"),
    ({"learner": {"batch_size": None, "buffer_size": 100}}, "got 256, the default of algo 'pvp'"),
    ({"human": {"delay": 10**9}}, "human.delay must be < 144 (the time limit of task 'minigrid-empty'"),
    ({"task": "minigrid-tworoom", "human": {"delay": 40}}, "human.delay must be < 40"),
    ({"learner": {"hidden": []}}, "learner.hidden must be a non-empty list of layer sizes in [1, 16384], got []"),
    ({"learner": {"hidden": [10**9]}}, "learner.hidden must be a non-empty list"),
    ({"task": "highway", "learner": {"hidden": [16384, 16384]}}, "268,435,456 weights between its hidden layers"),
    ({"learner": {"hidden": [64]}}, "learner.hidden: algo 'pvp' on task 'minigrid-empty' uses the MiniGrid CNN"),
    ({"algo": "bc", "learner": {"hidden": [64, 64]}}, "algo 'bc' on task 'minigrid-empty' uses the MiniGrid CNN"),
    ({"task": "highway", "algo": "ppo", "learner": {"hidden": [64]}}, "uses Stable-Baselines3's own networks"),
    ({"learner": {"learning_starts": 100_000}}, "learner.learning_starts must be <= steps (200), got 100000"),
    ({"learner": {"lr": 10.0}}, "learner.lr must be in (0, 1], got 10.0"),
    ({"learner": {"exploration_schedule": "fast"}}, "exploration_schedule must be one of 'standard', 'appendix'"),
    ({"learner": {"td_loss": "l1"}}, "learner.td_loss must be one of 'mse', 'huber', got 'l1'"),
    ({"task": "highway", "algo": "td3", "learner": {"exploration_noise": 100.0}}, "exploration_noise must be in [0, 2"),
    ({"task": "highway", "learner": {"target_noise_clip": 5.0}}, "target_noise_clip must be in [0, 2]"),
    ({"task": "highway", "algo": "sac-lag", "learner": {"cost_limit": -1.0}}, "learner.cost_limit must be >= 0"),
    ({"task": "highway", "algo": "sac-lag", "learner": {"lagrange_lr": 0.0}}, "learner.lagrange_lr must be in (0, 1]"),
    ({"algo": "hg-dagger", "learner": {"rounds": 0}}, "learner.rounds must be >= 1, got 0"),
    ({"algo": "hg-dagger", "learner": {"warmup_steps": 500}}, "learner.warmup_steps must be < steps (200)"),
    ({"eval": {"episodes": 201}}, "eval.episodes must be <= 200 (the test and validation seeds"),
    ({"task_options": {"foo": 1}}, "task_options: task 'minigrid-empty' takes no option 'foo' (task_options.foo)"),
    ({"task_options": {"size": "x"}}, "task_options {'size': 'x'} do not make MiniGrid-Empty-Random-6x6-v0"),
    ({"task": "highway", "task_options": {"lanes": 3}}, "task 'highway' takes no option 'lanes'"),
    ({"task": "highway", "human": {"delay": 300}}, "human.delay must be < 300 (the time limit of task 'highway'"),
    ({"task": "highway", "task_options": {"duration": 5}, "human": {"delay": 50}}, "human.delay must be < 50 "),
    ({"run": {"monitor_bound": "yes"}}, "run.monitor_bound must be one of 'off', 'log', 'stop', got 'yes'"),
    ({"algo": "dqn", "run": {"monitor_bound": "log"}},
     "run.monitor_bound must be 'off' for algo 'dqn' with this human, got 'log': no human shares control"),
    ({"algo": "bc", "steps": 100, "learner": {"batch_size": 100}, "run": {"monitor_bound": "log"}},
     "the demonstrator takes over at every step"),
    ({"human": {"kind": "keyboard"}, "run": {"monitor_bound": "stop"}}, "a keyboard person's kappa and epsilon"),
    ({"task": "highway", "human": {"action_noise": "gaussian", "action_sigma": 0.1}, "run": {"monitor_bound": "log"}},
     "human.action_noise 'gaussian' samples the actions: epsilon is no parameter"),
    ({"run": {"person_checkpoint_every": 0}}, "run.person_checkpoint_every must be >= 1 (leave it out: every episode"),
    ({"human": {"kind": "keyboard", "rate": 0.0}}, "human.rate must be in [0.5, 100] steps per second, got 0.0"),
]


@pytest.mark.parametrize("overrides, message", REFUSED, ids=[m[:40] for _, m in REFUSED])
def test_a_value_without_meaning_is_refused_naming_key_and_value(tmp_path, overrides, message):
    cfg = _cfg(**overrides)
    with pytest.raises(ValueError) as err:
        validate_config(cfg)
    assert message in str(err.value)
    with pytest.raises(ValueError, match="config key"):
        train(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("overrides", [
    {"learner": {"max_grad_norm": None}},  # no clipping
    {"learner": {"max_grad_norm": 10.0}},
    {"task": "highway", "algo": "haco", "learner": {"haco_cost": "cosine-start"}},  # haco's default, refused before
    {"task": "highway", "learner": {"hidden": [64, 32]}},  # TD3's MLP uses it
    {"steps": 60, "algo": "dqn", "learner": {"batch_size": None, "learning_starts": None}},  # appendix F's defaults
    {"human": {"delay": 143}},
    {"task_options": {"size": 8}, "human": {"delay": 200}},  # a larger grid has a longer time limit (256)
    {"algo": "bc", "steps": 100, "learner": {"batch_size": 100}},
    {"run": {"monitor_bound": "stop"}, "human": {"kappa": 0.2, "delay": 3, "kappa_end": 0.5}},  # fatigue: start values
    {"task": "highway", "algo": "haco", "run": {"monitor_bound": "log"}},
])
def test_meaningful_values_pass(overrides):
    validate_config(_cfg(**overrides))


def test_the_cli_names_a_bad_value_in_one_line_with_status_2(tmp_path, capsys):
    out = tmp_path / "run"
    base = ["train", "--task", "minigrid-empty", "--steps", "200", "--no-progress", "--out", str(out)]
    for extra, message in [(["--set", "learner.max_grad_norm=-1"], "learner.max_grad_norm must be > 0"),
                           (["--delay", "1000000000"], "human.delay must be < 144"),
                           (["--set", "learner.batch_size=1000000000000"], "learner.batch_size must be <= 200"),
                           (["--set", "human.epsilon.x=1"], "config key human.epsilon.x: human.epsilon is a value"),
                           (["--set", "steps.x=1"], "config key steps.x: steps is a value (200)"),
                           (["--set", "task_options.foo=1"], "takes no option 'foo' (task_options.foo)")]:
        assert cli_main(base + extra) == 2, extra
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert not out.exists()


@pytest.fixture
def no_cuda(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)


def test_cuda_without_a_cuda_device_is_refused_in_train_and_dry_run(tmp_path, capsys, no_cuda):
    with pytest.raises(ValueError, match=r"learner.device is 'cuda', but this torch .* sees no CUDA device"):
        validate_config(_cfg(learner={"device": "cuda"}))
    argv = ["train", "--task", "minigrid-empty", "--steps", "200", "--set", 'learner.device="cuda"', "--out",
            str(tmp_path / "run")]
    assert cli_main(argv) == 2 and "sees no CUDA device" in capsys.readouterr().err
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\ntask = "minigrid-empty"\n[base.learner]\ndevice = "cuda:1"\n[axes]\nseed = [0]\n')
    assert cli_main(["sweep", str(spec), "--out", str(tmp_path / "sw"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert f"sweep spec {spec}: combination {{'seed': 0}}: config key learner.device is 'cuda:1'" in err


def test_a_cuda_index_beyond_the_devices_is_refused(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    validate_config(_cfg(learner={"device": "cuda:0"}))
    with pytest.raises(ValueError, match=r"'cuda:1', but torch sees 1 CUDA device\(s\) \(cuda:0 to cuda:0\)"):
        validate_config(_cfg(learner={"device": "cuda:1"}))


def test_validating_a_cpu_config_imports_no_torch():
    code = ("import sys; from pvp_hitl.config import RunConfig; from pvp_hitl.validation import validate_config; "
            "validate_config(RunConfig()); print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_sweep_dry_run_refuses_a_meaningless_value_naming_the_spec_file(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\ntask = "minigrid-empty"\n[base.learner]\nmax_grad_norm = -1.0\n[axes]\nseed = [0]\n')
    assert cli_main(["sweep", str(spec), "--out", str(tmp_path / "sw"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert f"sweep spec {spec}: [base]: config key learner.max_grad_norm must be > 0" in err and err.count("\n") == 1
    spec.write_text('[base]\ntask = "minigrid-empty"\nsteps = 200\n"steps.x" = 1\n[axes]\nseed = [0]\n')
    assert cli_main(["sweep", str(spec), "--out", str(tmp_path / "sw"), "--dry-run"]) == 2
    assert "config key steps.x: steps is a value (200), not a table" in capsys.readouterr().err


def test_resume_refuses_a_config_toml_edited_to_a_meaningless_value_naming_the_file(tmp_path):
    run = tmp_path / "run"
    train(_cfg(steps=120), run)
    text = (run / "config.toml").read_text()
    (run / "config.toml").write_text(text.replace("hidden = [\n    256,\n    256,\n]", "hidden = []"))
    with pytest.raises(ValueError) as err:
        resume(run, steps=200)
    assert f"{run / 'config.toml'}: config key learner.hidden must be a non-empty list" in str(err.value)
