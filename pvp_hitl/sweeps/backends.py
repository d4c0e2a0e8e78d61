"""Where the runs of a sweep execute: a local process pool or Ray (their results go to
:class:`pvp_hitl.sweeps.index.Index`).

Both backends call :func:`pvp_hitl.sweeps.worker.execute_group` with a list of task dicts (``id``,
``config``, ``dir``, ``lock``, ``fresh``): one run, or a group of compatible runs that the batched
engine trains together (``--batch K``). They get back one result dict per run (``status``
done/failed, ``summary``, ``error``, times, ``worker``, ``mode``); a failing run never stops the
others. A backend turns a dead worker (killed, out of memory) into results with ``crashed = True``.

* ``local``: :class:`concurrent.futures.ProcessPoolExecutor` with the ``forkserver`` context
  (``spawn`` where there is none), the training modules preloaded in the fork server (:data:`PRELOAD`); each worker
  process calls ``torch.set_num_threads(1)``. At most ``workers`` runs are submitted at a time, so a
  submitted run is a running one. The workers ignore SIGINT and SIGTERM and follow the driver's stop
  requests instead (:meth:`LocalBackend.stop`, shared memory): their runs end with a checkpoint.
* ``ray``: ``ray.remote(num_cpus=1)`` tasks; ``address`` joins a cluster with ``ray.init(address=...)``
  after a socket connect check (3 s) so an unreachable address fails at once instead of hanging;
  no address starts a local instance with ``workers`` (default: all) CPUs. A stop cancels its tasks:
  their runs resume from their last periodic checkpoints.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import signal
import socket
from typing import Any

from pvp_hitl.sweeps.index import Run
from pvp_hitl.sweeps.orphans import die_with_parent, watch_driver
from pvp_hitl.sweeps.worker import crashed_result, execute, execute_group

CONNECT_TIMEOUT = 3.0
DEFAULT_RAY_PORT = 6379
RAY_CLIENT_PORT = 10001
# imported once in the fork server, so a new worker does not pay for them (torch._dynamo: first optimizer step)
PRELOAD = ["pvp_hitl.run.trainer", "pvp_hitl.run.batched", "pvp_hitl.sweeps.worker", "pvp_hitl.tasks.minigrid",
           "pvp_hitl.tasks.highway", "torch._dynamo", "pvp_hitl.sweeps.backends", "pvp_hitl.sweeps.forkserver_guard"]



# -- execution ----------------------------------------------------------------------------------


def _init_worker(driver: int, stop: Any) -> None:
    import torch

    from pvp_hitl.run.signals import follow

    torch.set_num_threads(1)
    follow(lambda: (stop[0], stop[1]))  # the driver's (level, signal), not this process's own signals
    die_with_parent(signal.SIGKILL)
    watch_driver(driver)


class LocalBackend:
    """A process pool of ``workers`` processes (default ``os.cpu_count()``)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        methods = mp.get_all_start_methods()
        self.ctx = mp.get_context("forkserver" if "forkserver" in methods else "spawn")
        if self.ctx.get_start_method() == "forkserver":
            self.ctx.set_forkserver_preload(PRELOAD)
        self.pool: cf.ProcessPoolExecutor | None = None
        self._stop = self.ctx.RawArray("i", 2)  # (level, signal number) of the driver's stop request

    def submit(self, task: list[dict[str, Any]]) -> cf.Future:
        if self.pool is None or getattr(self.pool, "_broken", False):
            if self.pool is not None:
                self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = cf.ProcessPoolExecutor(self.workers, mp_context=self.ctx, initializer=_init_worker,
                                               initargs=(os.getpid(), self._stop))
        return self.pool.submit(execute_group, task)

    def wait(self, handles: list[cf.Future], timeout: float) -> list[cf.Future]:
        done, _ = cf.wait(handles, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return list(done)

    def result(self, handle: cf.Future, task_ids: list[str]) -> list[dict[str, Any]]:
        try:
            return handle.result()
        except Exception as err:  # BrokenProcessPool: a worker died
            return [crashed_result(task_id, err) for task_id in task_ids]

    def stop(self, name: str, now: bool = False) -> bool:
        """Ask the running runs to stop as a signal ``name`` asks a single run (``now``: as a second one)."""
        self._stop[1] = signal.Signals[name].value
        self._stop[0] = 2 if now else 1
        return True

    def shutdown(self, abort: bool = False) -> None:
        """Stop the pool; ``abort`` (the driver was interrupted) also kills the running runs."""
        if self.pool is not None:
            processes = list((getattr(self.pool, "_processes", None) or {}).values()) if abort else []
            self.pool.shutdown(wait=not abort, cancel_futures=True)
            for proc in processes:
                proc.kill()  # the workers ignore SIGTERM (they follow the driver's stop requests)
            self.pool = None


def _host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` to check, or None for the addresses Ray resolves itself (``auto``, ``local``)."""
    if address in ("auto", "local"):
        return None
    client = address.startswith("ray://")
    rest = address.removeprefix("ray://").split("/", 1)[0]
    host, sep, port = rest.rpartition(":")
    if not sep or "]" in port:  # no port given
        host, port = rest, str(RAY_CLIENT_PORT if client else DEFAULT_RAY_PORT)
    host = host.strip("[]")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"bad Ray address {address!r}: expected host:port, ray://host:port or auto")
    return host, int(port)


def check_reachable(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Raise a clear error unless a TCP connection to the Ray address opens within ``timeout`` s."""
    target = _host_port(address)
    if target is None:
        return
    try:
        with socket.create_connection(target, timeout=timeout):
            pass
    except OSError as err:
        raise RuntimeError(f"cannot reach the Ray cluster at {address} ({target[0]}:{target[1]}) within "
                           f"{timeout:g} s: {err}. Is `ray start --head` running there?") from None


class RayBackend:
    """Ray tasks with one CPU each, on a local instance or the cluster at ``address``."""

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        if address is not None:
            check_reachable(address)
        try:
            import ray
        except ImportError:
            raise RuntimeError("the ray backend needs Ray: pip install 'pvp-hitl[ray]'") from None
        self.ray = ray
        self.started = not ray.is_initialized()
        if self.started:
            kwargs: dict[str, Any] = {"log_to_driver": False, "include_dashboard": False}
            if address is None:
                kwargs["num_cpus"] = workers or os.cpu_count() or 1
            else:
                kwargs["address"] = address
            ray.init(**kwargs)
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = workers or max(cpus, 1)
        self.remote = ray.remote(num_cpus=1, max_retries=1)(execute_group)
        self.outstanding: set[Any] = set()

    def submit(self, task: list[dict[str, Any]]) -> Any:
        ref = self.remote.remote(task)
        self.outstanding.add(ref)
        return ref

    def wait(self, handles: list[Any], timeout: float) -> list[Any]:
        ready, rest = self.ray.wait(handles, num_returns=1, timeout=timeout)
        if ready and rest:
            more, _ = self.ray.wait(rest, num_returns=len(rest), timeout=0)
            ready += more
        return ready

    def result(self, handle: Any, task_ids: list[str]) -> list[dict[str, Any]]:
        self.outstanding.discard(handle)
        try:
            return self.ray.get(handle)
        except Exception as err:  # a worker or node died (Ray already retried once)
            return [{**crashed_result(task_id, err), "crashed": False} for task_id in task_ids]

    def stop(self, name: str, now: bool = False) -> bool:
        """Cancel the running tasks (they resume from their last periodic checkpoints); False: not a clean stop."""
        for ref in self.outstanding:
            self.ray.cancel(ref, force=True)
        self.outstanding.clear()
        return False

    def shutdown(self, abort: bool = False) -> None:
        if abort:
            for ref in self.outstanding:
                self.ray.cancel(ref, force=True)
        if self.started and self.ray.is_initialized():
            self.ray.shutdown()


def make_backend(name: str, workers: int | None = None, address: str | None = None) -> LocalBackend | RayBackend:
    if name == "local":
        return LocalBackend(workers)
    if name == "ray":
        return RayBackend(workers, address)
    raise ValueError(f"unknown sweep backend {name!r}; known: local, ray")


__all__ = ["LocalBackend", "RayBackend", "Run", "check_reachable", "execute", "make_backend"]
