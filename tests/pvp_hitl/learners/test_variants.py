"""pvp_hitl/learners/variants.py: ``learner.precision = "auto"``, chosen per CPU and learner, once."""

import pytest

from pvp_hitl.config import LearnerConfig
from pvp_hitl.learners.variants import cpu_flags, resolve_learner_config, resolve_precision, variant

ZEN4 = frozenset({"avx512f", "avx512_bf16", "avx512_vnni"})
SAPPHIRE_RAPIDS = ZEN4 | {"amx_bf16", "amx_tile", "amx_int8"}
OLDER = frozenset({"avx2", "avx512f"})


@pytest.mark.parametrize(("base", "flags", "device", "expected"), [
    ("td3", ZEN4, "cpu", "bf16"), ("sac", ZEN4, "cpu", "bf16"),
    ("dqn", ZEN4, "cpu", "fp32"), ("imitation", ZEN4, "cpu", "fp32"),
    ("td3", SAPPHIRE_RAPIDS, "cpu", "fp32"), ("td3", OLDER, "cpu", "fp32"), ("td3", frozenset(), "cpu", "fp32"),
    ("td3", ZEN4, "cuda", "fp32"), ("td3", ZEN4, "cuda:0", "fp32"),
])
def test_auto_is_bf16_only_for_mlp_learners_on_cpus_with_avx512_bf16_and_no_amx(base, flags, device, expected):
    assert resolve_precision("auto", base, device, flags) == expected


@pytest.mark.parametrize("explicit", ["fp32", "bf16"])
def test_an_explicit_precision_is_kept_on_every_cpu(explicit):
    for flags in (ZEN4, SAPPHIRE_RAPIDS, OLDER):
        assert resolve_precision(explicit, "td3", "cpu", flags) == explicit
        assert resolve_precision(explicit, "dqn", "cpu", flags) == explicit


def test_the_resolved_config_never_says_auto_and_resolving_again_changes_nothing():
    for algo, discrete in (("pvp", False), ("pvp", True), ("haco", False), ("hg-dagger", True)):
        v = variant(algo, discrete)
        once = resolve_learner_config(LearnerConfig(), v)
        assert once.precision in ("fp32", "bf16")
        assert resolve_learner_config(once, v) == once
    assert resolve_learner_config(LearnerConfig(), variant("pvp", True)).precision == "fp32"  # the CNN


def test_this_machines_flags_are_read_from_proc_cpuinfo():
    flags = cpu_flags()
    assert isinstance(flags, frozenset)
    expected = "bf16" if ("avx512_bf16" in flags and "amx_bf16" not in flags) else "fp32"
    assert resolve_precision("auto", "td3", "cpu") == expected


def test_sac_lag_is_sac_with_a_safety_cost_critic_on_the_task_reward():
    v = variant("sac-lag", discrete=False)
    assert (v.base, v.reward, v.human, v.cost_signal, v.lagrangian) == ("sac", True, False, "safety", True)
