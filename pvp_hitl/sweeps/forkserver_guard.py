"""Imported by the sweep's fork server only (:data:`pvp_hitl.sweeps.backends.PRELOAD`): the fork
server ends when the driver that started it dies (:mod:`pvp_hitl.sweeps.orphans`)."""

import signal

from pvp_hitl.sweeps.orphans import die_with_parent

die_with_parent(signal.SIGKILL)
