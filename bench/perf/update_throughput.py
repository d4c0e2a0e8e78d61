"""Learner update throughput: gradient updates/s of our TD3 / PVP-TD3 and DQN / PVP-DQN against
Stable-Baselines3's ``TD3`` and ``DQN`` with identical networks, on pre-filled buffers.

    python bench/perf/update_throughput.py                 # both families, 5 rounds
    python bench/perf/update_throughput.py --family td3 --rounds 7

Setup (appendix F / our defaults): TD3 — actor and twin critics MLP 256×2, batch 100, Adam 1e-4,
policy delay 2, target noise 0.2 / 0.5, one update per call; DQN — the MiniGrid CNN (ours; passed to
SB3 as its features extractor with ``net_arch=[]``, so SB3's Q-network is the same conv stack + linear
head), batch 256, Adam 1e-4, a polyak target update (τ = 0.005) after every 32 updates (one env
step of appendix F's schedule) for both. SB3 keeps its own loss choices (Huber loss and gradient-norm
clipping for DQN, MSE for TD3). Buffers hold 50K synthetic transitions (``_common.synthetic_transitions``);
ours sample N/2 + N/2 from the balanced pair for PVP, one buffer for the baselines. All contenders
run single-threaded in this one process, interleaved round by round; ratios are paired per round.
Writes ``bench/results/update_throughput.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from _common import interleave, machine, print_table, setup_torch, summarize, synthetic_transitions, write_json  # noqa: E402

from pvp_hitl.config import LearnerConfig  # noqa: E402
from pvp_hitl.learners.buffers import BalancedSampler, buffer_factory  # noqa: E402
from pvp_hitl.learners.dqn import DQNLearner  # noqa: E402
from pvp_hitl.learners.networks import MiniGridCNN  # noqa: E402
from pvp_hitl.learners.td3 import TD3Learner  # noqa: E402
from pvp_hitl.learners.variants import resolve_learner_config, variant  # noqa: E402

FILL = 50_000
HIGHWAY_OBS = gym.spaces.Box(-1.0, 1.0, (35,), np.float32)
HIGHWAY_ACT = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
MINIGRID_OBS = gym.spaces.Box(0, 255, (7, 7, 3), np.uint8)
MINIGRID_ACT = gym.spaces.Discrete(7)
DQN_STEP = 32  # gradient steps per environment step (appendix F); one target update after them


# -- ours -----------------------------------------------------------------------------------------
def ours(algo: str, discrete: bool, updates: int):
    v = variant(algo, discrete)
    cfg = resolve_learner_config(LearnerConfig(), v)
    if discrete:
        learner = DQNLearner(MINIGRID_OBS.shape, MINIGRID_ACT.n, cfg, v, seed=0, total_steps=100_000)
        factory = buffer_factory(FILL, MINIGRID_OBS, MINIGRID_ACT)
    else:
        learner = TD3Learner(35, 2, cfg, v, seed=0)
        factory = buffer_factory(FILL, HIGHWAY_OBS, HIGHWAY_ACT)
    sampler = BalancedSampler(factory, balanced=v.balanced, use_novice=v.novice_data)
    for tr in synthetic_transitions(FILL, discrete):
        if not v.human:
            tr = {**tr, "intervene": False, "takeover_start": False}
        sampler.add(**tr)
    batch_size, gen = cfg.batch_size, learner.generator

    def run() -> int:
        for i in range(updates):
            learner.update(sampler.sample(batch_size, gen))
            if discrete and (i + 1) % DQN_STEP == 0:
                learner.end_of_step()
        return updates

    run()  # warm-up (allocator, first-call overheads)
    return run


# -- Stable-Baselines3 ----------------------------------------------------------------------------
class _SpacesOnly(gym.Env):
    """An env that only declares the spaces (SB3 needs one to build the model)."""

    def __init__(self, obs_space: gym.Space, act_space: gym.Space) -> None:
        self.observation_space, self.action_space = obs_space, act_space

    def reset(self, *, seed=None, options=None):
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


def sb3_cnn_extractor(our_forward: bool = False):
    """Our MiniGrid CNN as an SB3 features extractor: its conv layers (``MiniGridCNN.features``, the
    reference nn.Conv2d stack) or, with ``our_forward``, its fast forward (``MiniGridCNN.encode``).
    SB3 transposes the map to channels first and passes it as float, not normalised."""
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class MiniGridExtractor(BaseFeaturesExtractor):
        def __init__(self, observation_space: gym.Space, n_actions: int = 7) -> None:
            cnn = MiniGridCNN(n_actions, (7, 7, 3))
            super().__init__(observation_space, features_dim=cnn.head.in_features)
            self.cnn = cnn if our_forward else None
            self.features = cnn.features

        def forward(self, obs: torch.Tensor) -> torch.Tensor:  # (B, 3, 7, 7)
            if self.cnn is not None:
                return self.cnn.encode(obs.permute(0, 2, 3, 1))
            return self.features(obs * 0.1)

    return MiniGridExtractor


def sb3_td3_kwargs() -> dict:
    return dict(policy_kwargs=dict(net_arch=[256, 256]), learning_rate=1e-4, batch_size=100, tau=0.005, gamma=0.99,
                policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.5, device="cpu", seed=0)


def sb3_dqn_kwargs(our_forward: bool = False) -> dict:
    return dict(policy_kwargs=dict(features_extractor_class=sb3_cnn_extractor(our_forward), net_arch=[],
                                   normalize_images=False),
                learning_rate=1e-4, batch_size=256, tau=0.005, gamma=0.99, target_update_interval=1,
                exploration_initial_eps=0.0, exploration_final_eps=0.05, exploration_fraction=0.3,
                device="cpu", seed=0)


def sb3(discrete: bool, updates: int, our_forward: bool = False):
    from stable_baselines3 import DQN, TD3
    from stable_baselines3.common.logger import configure

    if discrete:
        model = DQN("CnnPolicy", _SpacesOnly(MINIGRID_OBS, MINIGRID_ACT), buffer_size=FILL, learning_starts=0,
                    **sb3_dqn_kwargs(our_forward))
    else:
        model = TD3("MlpPolicy", _SpacesOnly(HIGHWAY_OBS, HIGHWAY_ACT), buffer_size=FILL, learning_starts=0,
                    **sb3_td3_kwargs())
    model.set_logger(configure(None, []))
    rb = model.replay_buffer
    for tr in synthetic_transitions(FILL, discrete):
        o, o2 = (tr["obs"].transpose(2, 0, 1), tr["next_obs"].transpose(2, 0, 1)) if discrete else (tr["obs"],
                                                                                                       tr["next_obs"])
        rb.add(o[None], o2[None], np.asarray(tr["action"])[None], np.array([tr["reward"]]), np.array([tr["done"]]),
               [{}])

    def run() -> int:
        if discrete:
            for _ in range(updates // DQN_STEP):
                model.train(gradient_steps=DQN_STEP, batch_size=256)
                model._on_step()  # the target update of one env step
        else:
            model.train(gradient_steps=updates, batch_size=100)
        return updates

    run()
    return run


def td3_matmul_floor(updates: int, critic_rows: int = 100):
    """Only the matrix products of TD3 updates (the 256×256 hidden layers, which are most of the work):
    target actor + target critics, online critics forward and backward, and every second update the
    actor step. ``critic_rows`` = 100 for TD3; PVP-TD3 evaluates its critics on 150 rows (Q(s, a)
    for all 100 steps and Q(s, a_n) for the 50 taken-over ones). No implementation of these updates
    can be faster than this."""
    g = torch.Generator().manual_seed(0)
    r = lambda *s: torch.randn(*s, generator=g)  # noqa: E731
    h, w, w2 = r(100, 256), r(256, 256), r(2, 256, 256)
    t_in, x2, g2 = r(2, 100, 256), r(2, critic_rows, 256), r(2, critic_rows, 256)

    def run() -> int:
        for i in range(updates):
            h @ w  # noqa: B018  target actor
            torch.bmm(t_in, w2)  # target critics
            torch.bmm(x2, w2)  # critics
            torch.bmm(x2.transpose(1, 2), g2)  # their weight gradients
            torch.bmm(g2, w2.transpose(1, 2))  # their input gradients
            if i % 2:  # actor step: actor, Q1, Q1's input gradient, actor weight and input gradients
                h @ w, h @ w, h @ w.t(), h.t() @ h, h @ w.t()  # noqa: B018
        return updates

    run()
    return run


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--family", choices=["td3", "dqn", "all"], default="all")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--td3-updates", type=int, default=400, help="updates per contender and round")
    p.add_argument("--dqn-updates", type=int, default=320, help="updates per contender and round (multiple of 32)")
    args = p.parse_args()
    setup_torch()
    info = machine()
    results = {}
    if args.family in ("td3", "all"):
        n = args.td3_updates
        runs = interleave({"ours TD3": ours("td3", False, n), "ours PVP-TD3": ours("pvp", False, n),
                           "SB3 TD3": sb3(False, n), "matmul floor TD3": td3_matmul_floor(n),
                           "matmul floor PVP-TD3": td3_matmul_floor(n, critic_rows=150)}, args.rounds)
        results["td3"] = summarize(runs, {name: "SB3 TD3" for name in runs if name != "SB3 TD3"})
        print_table("TD3 family: gradient updates/s (batch 100, MLP 256x2)", results["td3"], "updates/s")
    if args.family in ("dqn", "all"):
        n = args.dqn_updates
        runs = interleave({"ours DQN": ours("dqn", True, n), "ours PVP-DQN": ours("pvp", True, n),
                           "SB3 DQN": sb3(True, n), "SB3 DQN + our CNN fwd": sb3(True, n, our_forward=True)},
                          args.rounds)
        results["dqn"] = summarize(runs, {"ours DQN": "SB3 DQN", "ours PVP-DQN": "SB3 DQN",
                                          "SB3 DQN + our CNN fwd": "SB3 DQN"})
        print_table("DQN family: gradient updates/s (batch 256, MiniGrid CNN)", results["dqn"], "updates/s")
    path = write_json("update_throughput", {"args": vars(args), "results": results}, info)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
