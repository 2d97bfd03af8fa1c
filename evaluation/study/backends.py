"""Where the runs of a plan fly: a local process pool (the default) or a Ray cluster.

    backend = PoolBackend(processes=2)            # or RayBackend("local") / RayBackend("host:6379")
    for record in backend.run(specs, code_version):
        store.add(record)                         # as each run completes, in any order

A backend yields each ``RunRecord`` as its run completes. Every run is
``evaluation.study.worker.run_spec`` in a worker process (a fresh learner and platform a
run), a function of its spec, so the records are the same whichever the backend (the wall
time apart). A record of another
code version than the sweep's (a Ray node with another checkout) is a ``BackendError``.
A run that raises does not stop the others: the backend goes on and raises one
``BackendError`` naming the failed runs at the end. Stopping the iteration (or Ctrl-C)
cancels the runs not started and ends those in flight.

Ray (the optional extra ``ray``): ``RayBackend("local")`` starts a Ray of its own in this
process (``processes`` CPUs; shut down at the end) unless one is running already, which it
then uses; an address (``host:port`` of a cluster's GCS, ``ray://host:port``, ``auto``)
connects to a running cluster, whose nodes must have this project installed at the same
code version (``ray://`` is Ray Client, which needs ``ray[client]``). An address that does not answer within ``connect_timeout_s`` is a
``BackendError``, not a hang.
"""

import concurrent.futures as cf
import importlib
import multiprocessing
import os
import socket
import threading
from collections.abc import Iterator, Sequence
from typing import Any, Protocol

from evaluation.study.errors import BackendError
from evaluation.study.records import RunRecord, RunSpec
from evaluation.study.version import same_code, study_code_version
from evaluation.study.worker import run_spec


class Backend(Protocol):
    name: str
    processes: int  # how many runs fly at once

    def run(self, specs: Sequence[RunSpec], code_version: str) -> Iterator[RunRecord]: ...


def _checked(record: RunRecord, code_version: str) -> RunRecord:
    if not same_code(record.code_version, code_version):
        raise BackendError(
            f"the run {record.spec.label()} was flown by code version {record.code_version},"
            f" the sweep is of {code_version}: every worker must run the same code"
        )
    return record


def _failures(failed: list[tuple[RunSpec, BaseException]]) -> BackendError:
    first_spec, first_exc = failed[0]
    return BackendError(
        f"{len(failed)} run(s) failed; the first, {first_spec.label()}: "
        f"{type(first_exc).__name__}: {first_exc}"
    )


def default_processes() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)


def _warm_up() -> None:
    """A pool worker's start: its code version, of the sources as it imported them."""
    study_code_version()


class PoolBackend:
    """A ``ProcessPoolExecutor`` of ``processes`` spawned processes (fresh interpreters:
    no state of the parent, JSBSim or OpenCV, is forked into them)."""

    name = "pool"

    def __init__(self, processes: int | None = None) -> None:
        n = default_processes() if processes is None else processes
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise BackendError(f"processes must be an int >= 1, got {processes!r}")
        self.processes = n

    def run(self, specs: Sequence[RunSpec], code_version: str) -> Iterator[RunRecord]:
        if not specs:
            return
        failed: list[tuple[RunSpec, BaseException]] = []
        pool = cf.ProcessPoolExecutor(
            max_workers=min(self.processes, len(specs)),
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_warm_up,
        )
        finished = False
        try:
            futures = {pool.submit(run_spec, spec): spec for spec in specs}
            for future in cf.as_completed(futures):
                spec = futures[future]
                try:
                    record = future.result()
                except cf.process.BrokenProcessPool as exc:
                    raise BackendError(
                        f"a worker process died in the run {spec.label()}: {exc}"
                    ) from exc
                except Exception as exc:  # the run's own error: reported at the end
                    failed.append((spec, exc))
                    continue
                yield _checked(record, code_version)
            finished = True
        finally:
            if finished:
                pool.shutdown(wait=True)
            else:  # stopped early (an error, Ctrl-C, the caller's break): end the runs
                _stop(pool)
        if failed:
            raise _failures(failed)


def _stop(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the runs in flight (their results are lost,
    not stored: a resumed sweep flies them again)."""
    # the executor has no public way to end running work: its worker processes are
    # ``_processes`` (CPython 3.8+), terminated here before the shutdown joins them
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=10.0)


# ---- Ray -----------------------------------------------------------------------------


def _import_ray() -> Any:
    try:
        return importlib.import_module("ray")
    except ImportError as exc:
        raise BackendError(
            "the Ray backend needs Ray: pip install -e '.[ray]' (ray==2.60.0)"
        ) from exc


def _host_port(address: str) -> tuple[str, int] | None:
    """The TCP endpoint of ``host:port`` or ``ray://host:port``; None for ``auto``."""
    rest = address.removeprefix("ray://")
    if rest == "auto":
        return None
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise BackendError(
            f"a Ray address is host:port, ray://host:port, auto or local, got {address!r}"
        )
    return host.strip("[]"), int(port)


def _check_reachable(address: str, timeout_s: float) -> None:
    endpoint = _host_port(address)
    if endpoint is None:
        return
    try:
        with socket.create_connection(endpoint, timeout=timeout_s):
            pass
    except OSError as exc:
        raise BackendError(f"the Ray cluster at {address} does not answer: {exc}") from exc


def _init_within(ray: Any, timeout_s: float, **kwargs: Any) -> None:
    """``ray.init(**kwargs)`` joining a running cluster, given up after ``timeout_s`` (in
    a daemon thread: a connection that never completes does not keep the process alive).
    Not for starting a local Ray: its processes die with the thread that started them
    (Linux's parent-death signal is per thread)."""
    error: list[BaseException] = []

    def connect() -> None:
        try:
            ray.init(**kwargs)
        except BaseException as exc:  # handed to the caller's thread
            error.append(exc)

    thread = threading.Thread(target=connect, name="ray-init", daemon=True)
    thread.start()
    thread.join(timeout_s)
    if thread.is_alive():
        raise BackendError(
            f"Ray did not connect within {timeout_s:g} s ({kwargs.get('address') or 'local'})"
        )
    if error:
        raise BackendError(f"Ray did not start: {error[0]}") from error[0]


class RayBackend:
    """The runs as Ray tasks of one CPU each (``address``: ``local`` or a cluster's)."""

    name = "ray"

    def __init__(
        self, address: str, processes: int | None = None, connect_timeout_s: float = 60.0
    ) -> None:
        if not isinstance(address, str) or not address:
            raise BackendError(f"a Ray address is a non-empty string, got {address!r}")
        if address != "local":
            _host_port(address)  # its form, before any connection
        n = default_processes() if processes is None else processes
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise BackendError(f"processes must be an int >= 1, got {processes!r}")
        self.address = address
        self.processes = n
        self.connect_timeout_s = connect_timeout_s
        self._started = False

    def connect(self) -> None:
        """Start or join Ray (idempotent); BackendError if it cannot."""
        ray = _import_ray()
        if ray.is_initialized():
            self._update_processes(ray)
            return
        if self.address == "local":
            # in this thread (see _init_within); Ray bounds its own start-up waits
            try:
                ray.init(num_cpus=self.processes, include_dashboard=False, log_to_driver=False)
            except Exception as exc:
                raise BackendError(f"a local Ray did not start: {exc}") from exc
        else:
            _check_reachable(self.address, min(10.0, self.connect_timeout_s))
            _init_within(ray, self.connect_timeout_s, address=self.address, log_to_driver=False)
        self._started = True
        self._update_processes(ray)

    def _update_processes(self, ray: Any) -> None:
        try:
            cpus = int(ray.cluster_resources().get("CPU", 0))
        except Exception:  # a client that cannot list resources: keep the given count
            return
        if cpus >= 1:
            self.processes = cpus

    def shutdown(self) -> None:
        if self._started:
            ray = _import_ray()
            ray.shutdown()
            self._started = False

    def run(self, specs: Sequence[RunSpec], code_version: str) -> Iterator[RunRecord]:
        if not specs:
            return
        self.connect()
        ray = _import_ray()
        remote = ray.remote(num_cpus=1, max_retries=0)(run_spec)
        failed: list[tuple[RunSpec, BaseException]] = []
        pending: dict[Any, RunSpec] = {}
        try:
            pending = {remote.remote(spec): spec for spec in specs}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    spec = pending.pop(ref)
                    try:
                        record = ray.get(ref)
                    except Exception as exc:  # the run's error, wrapped by Ray
                        failed.append((spec, exc))
                        continue
                    yield _checked(record, code_version)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            self.shutdown()
        if failed:
            raise _failures(failed)


def make_backend(processes: int | None = None, ray_address: str | None = None) -> Backend:
    """The pool, or Ray when given an address (``local`` for a Ray of this machine)."""
    if ray_address is None:
        return PoolBackend(processes)
    return RayBackend(ray_address, processes)
