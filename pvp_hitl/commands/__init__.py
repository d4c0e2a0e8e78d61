"""The subcommands of ``pvp-hitl`` (:mod:`pvp_hitl.cli` dispatches to them), one module each by idea.

* :mod:`~pvp_hitl.commands.human_flags` -- the simulated human's flags (train and rollout), from ``HumanParams``
* :mod:`~pvp_hitl.commands.rollout`     -- ``rollout``: a fixed novice with a simulated human
* :mod:`~pvp_hitl.commands.train`       -- ``train``: the flags, ``config_from_args`` and resume
* :mod:`~pvp_hitl.commands.evaluate`    -- ``eval`` and ``export``: what a saved run gives
* :mod:`~pvp_hitl.commands.sweep`       -- ``sweep`` and ``report``

Each ``main(argv) -> int`` parses its own arguments and reports errors by :func:`pvp_hitl.cli.fail`.
"""
