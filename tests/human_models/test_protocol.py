"""The human protocol's defaults (human_models/protocol.py): HumanBase and NoHuman."""

from human_models import Decision, Human, HumanBase, NoHuman


def test_no_human_never_intervenes_proposes_the_novices_action_and_has_no_random_state():
    human = NoHuman()
    human.reset(seed=3)
    assert [human.act(None, a, None) for a in (0, 5)] == [Decision(False, 0), Decision(False, 5)]
    assert isinstance(human, Human) and isinstance(human, HumanBase) and human.get_rng_state() is None


def test_no_human_is_still_pvp_hitls_public_no_human():
    import pvp_hitl

    assert pvp_hitl.NoHuman is NoHuman


def test_a_device_without_request_stop_still_counts_as_attending_and_one_with_it_is_interruptible():
    """request_stop is its own protocol: a device written with idle and episode_end only keeps its redraws."""
    from human_models import Attending, Interruptible

    class Redraws:
        def idle(self, *, evaluating=False):
            pass

        def episode_end(self, record):
            pass

    class Waits(Redraws):
        def request_stop(self, how):
            pass

    assert isinstance(Redraws(), Attending) and not isinstance(Redraws(), Interruptible)
    assert isinstance(Waits(), Attending) and isinstance(Waits(), Interruptible)
