"""pvp-hitl: Proxy Value Propagation and its baselines with simulated and real humans in the loop.

Entry points:

* :func:`make_task` — a task (environment + expert + violation oracle) by id; :func:`register_task`
  adds your own (``docs/tasks.md``);
* :func:`make_shared_env`, :func:`env`, :func:`raw_env` — the two-agent PettingZoo AEC environment;
* :func:`make_novice_env` or ``gym.make("pvp_hitl/MiniGrid-TwoRoom-v0")`` — the novice's gymnasium view
  with the human folded inside;
* :func:`load_policy` — a trained policy from a run directory, with ``predict(obs)``.
"""

# isort: off
from pvp_hitl import _blas  # noqa: F401 - first: before anything imports numpy (its BLAS kernel, _blas.py)
# isort: on
from importlib.metadata import PackageNotFoundError, version

from human_models import NoHuman
from pvp_hitl.envs.novice_env import NoviceEnv, make_novice_env
from pvp_hitl.envs.registration import env, gym_id, raw_env, register_gym_ids
from pvp_hitl.envs.shared_env import SharedControlEnv, make_shared_env
from pvp_hitl.tasks import make_task, register_task, task_ids

try:
    __version__ = version("pvp-hitl")
except PackageNotFoundError:  # a source checkout that is not installed
    __version__ = "0+unknown"

register_gym_ids()


def load_policy(run_dir, which: str = "final"):
    """A trained policy of the run in ``run_dir`` (see :func:`pvp_hitl.run.policy.load_policy`)."""
    from pvp_hitl.run.policy import load_policy as _load

    return _load(run_dir, which)


__all__ = [
    "NoHuman",
    "NoviceEnv",
    "SharedControlEnv",
    "__version__",
    "env",
    "gym_id",
    "load_policy",
    "make_novice_env",
    "make_shared_env",
    "make_task",
    "raw_env",
    "register_task",
    "task_ids",
]
