"""pvp-hitl: Proxy Value Propagation and its baselines with simulated and real humans in the loop.

Entry points:

* :func:`make_task` — a task (environment + expert + violation oracle) by id;
* :func:`make_shared_env` — the two-agent PettingZoo AEC shared-control environment;
* :func:`make_novice_env` — the novice's gymnasium view with the human folded inside.
"""

from pvp_hitl.envs.novice_env import NoHuman, NoviceEnv, make_novice_env
from pvp_hitl.envs.shared_env import SharedControlEnv, make_shared_env
from pvp_hitl.tasks import make_task, task_ids

__all__ = [
    "NoHuman",
    "NoviceEnv",
    "SharedControlEnv",
    "make_novice_env",
    "make_shared_env",
    "make_task",
    "task_ids",
]
