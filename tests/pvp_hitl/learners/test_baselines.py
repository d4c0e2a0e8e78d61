"""The human-in-the-loop baselines: BC, HG-DAgger, IWR (pvp_hitl/learners/imitation.py, whose losses are
tests/pvp_hitl/learners/test_imitation.py) and HACO, PVP w/ SP, HACO w/o SP (pvp_hitl/learners/sac.py) — SAC losses
against hand-computed values, short end-to-end runs."""

import copy
import json
import math

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch

from pvp_hitl.cli import main as cli_main
from pvp_hitl.config import LearnerConfig, RunConfig
from pvp_hitl.learners.imitation import ImitationLearner
from pvp_hitl.learners.losses import intervention_cost
from pvp_hitl.learners.sac import SACLearner
from pvp_hitl.learners.variants import resolve_learner_config, variant
from pvp_hitl.run.trainer import Trainer, train
from tests.pvp_hitl.learners.batches import continuous_batch as _batch
from tests.pvp_hitl.learners.batches import linear_q as _q
from tests.pvp_hitl.run.fakes import noisy_reward

GAMMA = 0.9
HIGHWAY_ALGOS = ("bc", "hg-dagger", "iwr", "haco", "haco-no-sp", "pvp-sp")
MINIGRID_ALGOS = ("bc", "hg-dagger", "iwr")


# -- losses ---------------------------------------------------------------------------------------
def _qc(s, a):
    """The linear cost critic by hand: Q^C = 0.5 s0 + s1 + a + 0.25."""
    return 0.5 * s[0] + s[1] + a + 0.25


LOG_STD, LOG_ALPHA = math.log(0.5), math.log(0.2)


def _sac(algo, **overrides):
    v = variant(algo, discrete=False)
    cfg = resolve_learner_config(LearnerConfig(hidden=[], gamma=GAMMA, **overrides), v)
    learner = SACLearner(obs_dim=2, act_dim=1, cfg=cfg, variant=v, seed=0)
    with torch.no_grad():  # linear critics; actor μ(s) = 0 and σ(s) = 0.5 whatever the state
        layer = learner.critic.layers[0]
        layer.weight.copy_(torch.tensor([[[1.0], [0.0], [2.0]], [[0.0], [1.0], [-1.0]]]))
        layer.bias.copy_(torch.tensor([[[0.5]], [[0.0]]]))
        learner.critic_target.load_state_dict(learner.critic.state_dict())
        if learner.cost_critic is not None:
            learner.cost_critic.layers[0].weight.copy_(torch.tensor([[[0.5], [1.0], [1.0]]]))
            learner.cost_critic.layers[0].bias.fill_(0.25)
            learner.cost_critic_target.load_state_dict(learner.cost_critic.state_dict())
        for head, bias in ((learner.actor.mean, 0.0), (learner.actor.log_std, LOG_STD)):
            head.weight.zero_()
            head.bias.fill_(bias)
        learner.log_alpha.fill_(LOG_ALPHA)
    return learner


def _next_actions(learner):
    """The noise the learner will draw next for a batch of 2, and a' = tanh(σ ξ), log π(a'|s') by hand."""
    g = torch.Generator()
    g.set_state(learner.generator.get_state())
    xi = torch.randn((2, 1), generator=g).numpy()[:, 0]
    u = 0.5 * xi
    log_prob = -0.5 * xi**2 - LOG_STD - 0.5 * math.log(2 * math.pi) - np.log(1 - np.tanh(u) ** 2)
    return np.tanh(u), log_prob


def test_haco_pvp_repo_proxy_term_soft_td_and_cost_critic_match_hand_computation():
    learner = _sac("haco-pvp-repo")
    b = _batch()
    a2, logp = _next_actions(learner)
    _, terms = learner.critic_loss(b)
    s, s2, done, intervene = b.obs.numpy(), b.next_obs.numpy(), b.done.numpy(), b.intervene.numpy()
    a, ah, an = b.action.numpy()[:, 0], b.action_human.numpy()[:, 0], b.action_novice.numpy()[:, 0]
    alpha = math.exp(LOG_ALPHA)
    # reward-free soft target, not masked at the takeover start (HACO)
    y = [GAMMA * (1 - done[i]) * (_q(s2[i], a2[i]).min() - alpha * logp[i]) for i in range(2)]
    td = sum(0.5 * np.mean([(_q(s[i], a[i])[k] - y[i]) ** 2 for i in range(2)]) for k in range(2))
    # proxy term −I·(Q(s,a_h) − Q(s,a_n)), summed over the twin critics
    cql = sum(np.mean([-intervene[i] * (_q(s[i], ah[i])[k] - _q(s[i], an[i])[k]) for i in range(2)])
              for k in range(2))
    # cost critic: unit cost on the takeover step, y_C = c + γ (1 − done) Q̂^C(s', a'), no entropy
    y_c = [intervene[i] + GAMMA * (1 - done[i]) * _qc(s2[i], a2[i]) for i in range(2)]
    cost = 0.5 * np.mean([(_qc(s[i], a[i]) - y_c[i]) ** 2 for i in range(2)])
    assert set(terms) == {"td", "cql", "cost"}
    assert terms["td"].item() == pytest.approx(td, rel=1e-5)
    assert terms["cql"].item() == pytest.approx(cql, rel=1e-6)
    # a_h − a_n = −1 on the taken-over step: Q1 gains 2·(−1), Q2 gains +1; mean over 2 steps, negated
    assert cql == pytest.approx((2.0 + -1.0) / 2)
    assert terms["cost"].item() == pytest.approx(cost, rel=1e-5)


def test_haco_cosine_cost_and_actor_objective_match_hand_computation():
    b = _batch()
    b.action_human, b.action_novice = torch.tensor([[1.0, 0.0], [0.0, 1.0]]), torch.tensor([[1.0, 1.0], [0.0, 1.0]])
    cost = intervention_cost(b.intervene, b.takeover_start, b.action_human, b.action_novice, "cosine").numpy()
    assert cost == pytest.approx([1 - 1 / math.sqrt(2), 0.0])  # the second step was not taken over
    unit = intervention_cost(b.intervene, b.takeover_start, b.action_human, b.action_novice, "unit").numpy()
    assert unit == pytest.approx([1.0, 0.0])

    learner = _sac("haco-pvp-repo")
    a, logp = _next_actions(learner)  # the same draw, now a ~ π(·|s) (μ and σ do not depend on the state)
    loss, _, _ = learner.actor_loss(_batch())
    s = _batch().obs.numpy()
    expected = np.mean([math.exp(LOG_ALPHA) * logp[i] - _q(s[i], a[i]).min() + _qc(s[i], a[i]) for i in range(2)])
    assert loss.item() == pytest.approx(expected, rel=1e-5)


def test_pvp_sp_pv_loss_and_masked_soft_td_match_hand_computation():
    learner = _sac("pvp-sp")
    b = _batch()
    a2, logp = _next_actions(learner)
    _, terms = learner.critic_loss(b)
    s, s2, done = b.obs.numpy(), b.next_obs.numpy(), b.done.numpy()
    a, ah, an = b.action.numpy()[:, 0], b.action_human.numpy()[:, 0], b.action_novice.numpy()[:, 0]
    y = [GAMMA * (1 - done[i]) * (_q(s2[i], a2[i]).min() - math.exp(LOG_ALPHA) * logp[i]) for i in range(2)]
    mask = [0.0, 1.0]  # TD masked at the takeover start, as PVP-TD3
    td = sum(0.5 * np.mean([(mask[i] * (_q(s[i], a[i])[k] - y[i])) ** 2 for i in range(2)]) for k in range(2))
    pv = sum(np.mean([[1.0, 0.0][i] * ((_q(s[i], ah[i])[k] - 1) ** 2 + (_q(s[i], an[i])[k] + 1) ** 2)
                      for i in range(2)]) for k in range(2))
    assert set(terms) == {"td", "pv"}
    assert terms["td"].item() == pytest.approx(td, rel=1e-5)
    assert terms["pv"].item() == pytest.approx(pv, rel=1e-6)


def test_haco_without_sp_is_deterministic_and_has_no_entropy_term():
    learner = _sac("haco-no-sp")
    b = _batch()
    _, terms = learner.critic_loss(b)
    s, s2, done, a = b.obs.numpy(), b.next_obs.numpy(), b.done.numpy(), b.action.numpy()[:, 0]
    y = [GAMMA * (1 - done[i]) * _q(s2[i], 0.0).min() for i in range(2)]  # a' = tanh μ(s') = 0, no log π
    td = sum(0.5 * np.mean([(_q(s[i], a[i])[k] - y[i]) ** 2 for i in range(2)]) for k in range(2))
    assert terms["td"].item() == pytest.approx(td, rel=1e-6)
    obs = np.array([0.3, -0.2], dtype=np.float32)
    assert np.array_equal(learner.act(obs, explore=True, step=0), learner.act(obs, explore=True, step=1))
    stochastic = _sac("haco")
    assert not np.array_equal(stochastic.act(obs, explore=True, step=0), stochastic.act(obs, explore=True, step=1))
    assert np.array_equal(stochastic.act(obs, explore=False, step=0), np.zeros(1, dtype=np.float32))


@pytest.mark.parametrize("algo", ["haco", "iwr"])
def test_a_restored_learner_takes_the_same_update(algo):
    v = variant(algo, discrete=False)
    cfg = resolve_learner_config(LearnerConfig(hidden=[8]), v)
    make = (lambda: SACLearner(2, 1, cfg, v, seed=1)) if algo == "haco" else \
        (lambda: ImitationLearner((2,), gym.spaces.Box(-1, 1, (1,)), cfg, v, seed=1))
    a, b = make(), make()
    a.update(_batch())
    b.load_state_dict(copy.deepcopy(a.state_dict()))  # as from a checkpoint file: no shared optimiser state
    b.rng.bit_generator.state = a.rng.bit_generator.state
    a.update(_batch())
    b.update(_batch())
    assert a.weights().keys() == b.weights().keys()
    assert all(torch.equal(a.weights()[k], b.weights()[k]) for k in a.weights())


# -- algos and configuration ----------------------------------------------------------------------
@pytest.mark.parametrize("algo", ["haco", "pvp-sp", "haco-no-sp"])
def test_sac_based_algos_on_a_discrete_task_are_a_clear_error(tmp_path, capsys, algo):
    with pytest.raises(ValueError, match=f"algo '{algo}' is SAC-based and needs a continuous action space"):
        variant(algo, discrete=True)
    assert cli_main(["train", "--task", "minigrid-empty", "--algo", algo, "--out", str(tmp_path / "run")]) == 2
    assert "needs a continuous action space (a continuous task such as highway)" in capsys.readouterr().err


def test_defaults_follow_appendix_f():
    haco = resolve_learner_config(LearnerConfig(), variant("haco", discrete=False))
    assert (haco.lr, haco.batch_size, haco.learning_starts, haco.gradient_steps, haco.tau, haco.gamma) == \
        (3e-4, 128, 100, 1, 0.005, 0.99)
    assert haco.haco_cost == "cosine-start" and haco.stop_td_at_takeover_start is False and haco.pv_coefficient == 1.0
    assert resolve_learner_config(LearnerConfig(), variant("haco-pvp-repo", discrete=False)).haco_cost == "unit"
    assert resolve_learner_config(LearnerConfig(), variant("pvp-sp", discrete=False)).stop_td_at_takeover_start
    pvp = resolve_learner_config(LearnerConfig(), variant("pvp", discrete=False))
    assert (pvp.lr, pvp.batch_size, pvp.haco_cost) == (1e-4, 100, None)  # unchanged
    v = variant("haco", discrete=False)
    with pytest.raises(ValueError, match="learner.haco_cost must be one of cosine-start, unit, cosine"):
        SACLearner(2, 1, resolve_learner_config(LearnerConfig(haco_cost="quadratic"), v), v, seed=0)


# -- end to end -----------------------------------------------------------------------------------
def _cfg(algo, task, steps=150, **learner):
    hidden = {"hidden": [32, 32]} if task == "highway" else {}
    return RunConfig.from_dict({
        "task": task, "algo": algo, "steps": steps, "seed": 0,
        "human": {"epsilon": 0.0, "kappa": 0.0},
        "learner": {"batch_size": 16, "learning_starts": 20, "gradient_steps": 1, **hidden, **learner},
        "eval": {"every": 0, "episodes": 1},
        "run": {"checkpoint_every": 50, "progress": False},
    })


@pytest.fixture(scope="module")
def pvp_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pvp") / "run"
    return out, train(_cfg("pvp", "highway"), out)


def _same_layout(run, summary, reference, ref_summary):
    assert {p.name for p in run.iterdir()} == {p.name for p in reference.iterdir()}
    assert summary.keys() == ref_summary.keys()
    assert json.loads((run / "summary.json").read_text()) == summary
    steps = pd.read_csv(run / "steps.csv")
    assert list(steps.columns) == list(pd.read_csv(reference / "steps.csv").columns)
    assert list(steps.step) == list(range(summary["total_steps"]))
    assert summary["human_steps"] == steps.intervene.sum()
    assert list(pd.read_csv(run / "eval.csv").columns) == list(pd.read_csv(reference / "eval.csv").columns)
    return steps


@pytest.mark.parametrize("algo", HIGHWAY_ALGOS)
def test_each_baseline_trains_on_highway_into_a_pvp_run_directory(tmp_path, pvp_run, algo):
    trainer = Trainer(_cfg(algo, "highway"), tmp_path / "run")
    summary = trainer.run()
    steps = _same_layout(tmp_path / "run", summary, *pvp_run)
    assert trainer.learner.n_updates > 0 and summary["final_eval"] is not None
    if algo == "hg-dagger":  # the novice's own steps are never stored
        assert trainer.sampler.size == summary["human_steps"] < summary["total_steps"]
    if algo == "bc":
        assert steps.intervene.all() and summary["intervention_rate"] == 1.0


@pytest.mark.parametrize("algo", MINIGRID_ALGOS)
def test_imitation_baselines_train_on_minigrid(tmp_path, algo):
    trainer = Trainer(_cfg(algo, "minigrid-empty", batch_size=32), tmp_path / "run")
    summary = trainer.run()
    assert (tmp_path / "run" / "weights.pt").exists() and summary["final_eval"] is not None
    assert trainer.learner.n_updates > 0


def test_bc_collects_the_demonstrations_then_trains_offline(tmp_path):
    cfg = _cfg("bc", "minigrid-empty", steps=5000, batch_size=32, bc_demo_steps=120, bc_epochs=2)
    trainer = Trainer(cfg, tmp_path / "run")
    summary = trainer.run()
    steps = pd.read_csv(tmp_path / "run" / "steps.csv")
    assert len(steps) == summary["total_steps"] == summary["human_steps"] == 120  # bc_demo_steps wins
    assert steps.intervene.all() and (steps.action_behavior == steps.action_human).all()
    assert (steps.violation_human == 0).all()  # a perfect simulated human demonstrates the expert
    assert trainer.learner.n_updates == math.ceil(2 * 120 / 32)  # all of them after the last demonstration
    saved = RunConfig.load(tmp_path / "run" / "config.toml")
    assert (saved.steps, saved.learner.learning_starts, saved.eval.every) == (120, 120, 0)


def test_bc_run_config_resolves_idempotently_so_a_resume_matches():
    from pvp_hitl.learners.variants import resolve_run_config

    v = variant("bc", discrete=True)
    given = RunConfig.from_dict({"task": "minigrid-empty", "algo": "bc", "steps": 30_000})
    before = given.to_dict()
    cfg = resolve_run_config(given, v)
    assert given.to_dict() == before  # the caller's config is not changed
    assert (cfg.steps, cfg.learner.learning_starts, cfg.learner.gradient_steps) == (30_000, 30_000, 2344)
    again = resolve_run_config(RunConfig.from_dict(cfg.to_dict()), v)
    assert again.to_dict() == cfg.to_dict()
    with pytest.raises(ValueError, match="learner.bc_demo_steps must be a positive integer"):
        resolve_run_config(RunConfig.from_dict({"algo": "bc", "learner": {"bc_demo_steps": 0}}), v)


def _noisy_highway():
    from pvp_hitl.tasks.highway import Highway

    return noisy_reward(Highway)()


def test_haco_is_reward_free(tmp_path):
    cfg = _cfg("haco", "highway", steps=100)
    train(cfg, tmp_path / "plain")
    train(_cfg("haco", "highway", steps=100), tmp_path / "noisy", task=_noisy_highway())
    a, b = (torch.load(tmp_path / d / "weights.pt", weights_only=True) for d in ("plain", "noisy"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
