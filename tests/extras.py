"""An optional extra a test needs: imported, or the test is skipped naming the extra to install; where
``PVP_HITL_EXTRAS=required`` (``.ci/run`` sets it, as it installs every extra) the skip is a failure, so CI
never skips a test silently."""

from __future__ import annotations

import importlib
import os
from types import ModuleType

import pytest


def require(module: str, extra: str) -> ModuleType:
    """``module``, imported; else skip (or, with ``PVP_HITL_EXTRAS=required``, fail) naming ``extra``."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        reason = f"needs the {extra!r} extra ({module}: {err}): pip install -e '.[{extra}]'"
        if os.environ.get("PVP_HITL_EXTRAS") == "required":
            pytest.fail(reason)
        pytest.skip(reason)
