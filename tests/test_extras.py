"""tests/extras.py: a missing extra skips a test naming it, and fails it where CI requires the extras."""

import pytest

from tests.extras import require


def test_a_missing_extra_skips_naming_it_and_fails_where_extras_are_required(monkeypatch):
    monkeypatch.delenv("PVP_HITL_EXTRAS", raising=False)
    with pytest.raises(pytest.skip.Exception, match=r"needs the 'nope' extra .*pip install -e '\.\[nope\]'"):
        require("no_such_module_pvp_hitl", "nope")
    monkeypatch.setenv("PVP_HITL_EXTRAS", "required")
    with pytest.raises(pytest.fail.Exception, match="needs the 'nope' extra"):
        require("no_such_module_pvp_hitl", "nope")
    assert require("json", "none").__name__ == "json"  # an installed module is returned
