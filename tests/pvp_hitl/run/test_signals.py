"""Stop signals (docs/design.md, "Stopping a run"): what the first, second and third SIGINT or SIGTERM ask."""

import os
import signal
import time

import pytest

from pvp_hitl.run import signals


def test_a_first_signal_asks_to_stop_a_second_to_stop_now_and_a_third_goes_to_the_previous_handler():
    before = signal.getsignal(signal.SIGINT)
    with signals.stop_on_signals():
        assert signals.stop_requested() is None
        signal.raise_signal(signal.SIGINT)
        assert signals.stop_requested() == "SIGINT" and not signals.stop_now()
        signal.raise_signal(signal.SIGTERM)  # a second signal of the other kind counts too
        assert signals.stop_requested() == "SIGINT" and signals.stop_now()
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before and signals.stop_requested() is None


def test_a_signal_the_process_ignores_stays_ignored():
    before = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with signals.stop_on_signals():
            signal.raise_signal(signal.SIGTERM)
            assert signals.stop_requested() is None
    finally:
        signal.signal(signal.SIGTERM, before)


def test_sigterm_outside_a_run_raises_interrupted_with_its_exit_status():
    with signals.raise_on_sigterm(), pytest.raises(signals.Interrupted) as err:
        signal.raise_signal(signal.SIGTERM)
    assert err.value.name == "SIGTERM" and signals.exit_status(err.value.name) == 143
    assert signals.exit_status("SIGINT") == 130


def test_a_summary_of_a_run_a_signal_stopped_is_interrupted_and_others_are_not():
    assert signals.interrupted({"stopped_by": "SIGTERM"})
    assert not any(signals.interrupted(s) for s in ({"stopped_by": None}, {"stopped_by": "human"}, {}, None))


def test_a_stop_requested_just_before_a_wait_on_a_person_ends_the_wait_at_once():
    """A signal between the loop's check and the device's wait used to leave the wait for a key forever."""
    with signals.stop_on_signals():
        signals.request_stop(signal.SIGTERM)
        with pytest.raises(KeyError, match="stopped by SIGTERM"), signals.interrupting(KeyError):
            raise AssertionError("the wait began")
        with signals.interrupting(KeyError, when=False):  # not a wait on a person: nothing raised
            pass


def test_a_signal_during_a_wait_tells_the_device_even_where_the_raised_error_is_swallowed():
    """The handler calls ``tell`` before it raises: a wait whose code swallows the error still learns of the stop."""
    told: list[str] = []
    with signals.stop_on_signals():
        with signals.interrupting(KeyError, tell=told.append):
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(1.0)  # the handler runs here
            except KeyError:  # as a renderer's ``except Exception`` would
                pass
        assert told == ["SIGTERM"] and signals.stop_requested() == "SIGTERM"
        with signals.interrupting(KeyError, when=False, tell=told.append):
            pass
    assert told == ["SIGTERM"]
