"""Where a sweep's chunks run: in this process, in a pool of local processes, or on Ray.

Each backend takes the chunks to run and calls ``on_done(k, results)`` in the driver's thread as
each chunk completes, in whatever order they complete; the driver writes the chunk at once.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import antenna
from antenna.extras import require
from antenna.sweep._worker import THREAD_ENV, RunResult, RunTask, error_text, init_worker, sweep_chunk

#: A chunk to run: its index and its runs.
Chunk = tuple[int, list[RunTask]]
OnDone = Callable[[int, list[RunResult]], None]
#: How often a chunk may kill its local worker before its runs are recorded as failed.
DEATHS_ALLOWED = 2
#: Ray's retries of a chunk whose worker died (then its runs are recorded as failed).
RAY_RETRIES = 3


def failed_rows(runs: Sequence[RunTask], error: str) -> list[RunResult]:
    """Every run of a chunk recorded as failed with ``error``.

    Parameters
    ----------
    runs : sequence of tuple
        The chunk's runs.
    error : str
        The error of each, ``"Type: message"``.

    Returns
    -------
    list of tuple
        ``(run, None, 0.0, error)`` per run.
    """
    return [(task[0], None, 0.0, error) for task in runs]


def _span(runs: Sequence[RunTask]) -> str:
    return f"runs {runs[0][0]}-{runs[-1][0]}" if runs else "no runs"


class Serial:
    """Every chunk in this process, one after the other (``workers=1``: no pool, no pickling)."""

    workers = 1

    def run(
        self, base_toml: str, experiment: str, options: Mapping[str, Any], chunks: Sequence[Chunk], on_done: OnDone
    ) -> None:
        """Run the chunks.

        Parameters
        ----------
        base_toml : str
            The base configuration's TOML.
        experiment : str
            The experiment's name.
        options : mapping
            The experiment's options.
        chunks : sequence of tuple
            ``(k, runs)`` of each chunk to run.
        on_done : callable
            Called with ``(k, results)`` as each chunk completes.
        """
        for k, runs in chunks:
            on_done(k, sweep_chunk(base_toml, experiment, options, runs))

    def close(self) -> None:
        """Nothing to release."""


@contextlib.contextmanager
def _thread_env() -> Iterator[None]:
    """The workers' environment while the pool spawns them: a spawned child inherits the
    driver's environment at its start, before numpy (and its BLAS) is imported in it."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update(THREAD_ENV)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class LocalPool:
    """Chunks on local processes (``spawn``: the engine has threads, which a fork would not carry).

    At most ``workers`` chunks are in flight, so that when a worker dies (the pool breaks) the
    chunks in flight are the only suspects: each is run again alone, in a new pool, and one
    that kills its worker again is recorded as failed (``WorkerDied``). Each worker exits on its
    own when the driver dies (:func:`antenna.sweep._worker.init_worker`).

    Parameters
    ----------
    workers : int
        The processes.
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def _pool(self, size: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=size,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=init_worker,
            initargs=(os.getpid(),),
        )

    def run(
        self, base_toml: str, experiment: str, options: Mapping[str, Any], chunks: Sequence[Chunk], on_done: OnDone
    ) -> None:
        """Run the chunks; a pool whose worker died is replaced and its chunks run again.

        Parameters
        ----------
        base_toml : str
            The base configuration's TOML.
        experiment : str
            The experiment's name.
        options : mapping
            The experiment's options.
        chunks : sequence of tuple
            ``(k, runs)`` of each chunk to run.
        on_done : callable
            Called with ``(k, results)`` as each chunk completes.
        """
        fresh: deque[Chunk] = deque(chunks)
        suspects: deque[Chunk] = deque()
        deaths: dict[int, int] = {}
        while fresh or suspects:
            pool = self._pool(min(self.workers, len(fresh) + len(suspects)))
            running: dict[Future[list[RunResult]], Chunk] = {}
            interrupted = True
            try:
                broken = False
                while (fresh or suspects or running) and not broken:
                    # A suspect runs alone: if the pool breaks again, it is the one.
                    queue = suspects if suspects else fresh
                    while queue and (len(running) < self.workers if queue is fresh else not running):
                        chunk = queue.popleft()
                        try:
                            with _thread_env():
                                running[pool.submit(sweep_chunk, base_toml, experiment, options, chunk[1])] = chunk
                        except BrokenProcessPool:
                            queue.appendleft(chunk)
                            broken = True
                            break
                    if broken or not running:
                        break
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                    for future in sorted(done, key=lambda f: running[f][0]):
                        error = future.exception()
                        if isinstance(error, BrokenProcessPool):
                            broken = True
                            continue
                        k, runs = running.pop(future)
                        on_done(k, failed_rows(runs, error_text(error)) if error else future.result())
                if broken:
                    # Every chunk in flight was killed with the pool (but one that finished just
                    # before): run each again, alone.
                    for future, (k, runs) in sorted(running.items(), key=lambda item: item[1][0]):
                        if future.done() and not future.cancelled() and future.exception() is None:
                            on_done(k, future.result())
                            continue
                        deaths[k] = deaths.get(k, 0) + 1
                        if deaths[k] >= DEATHS_ALLOWED:
                            message = f"WorkerDied: a worker process died {deaths[k]} times running chunk {k}"
                            on_done(k, failed_rows(runs, f"{message} ({_span(runs)})"))
                        else:
                            suspects.append((k, runs))
                    running.clear()
                interrupted = False
            finally:
                if interrupted:
                    # Ctrl-C or an error in the driver: stop the workers now, not after their chunks.
                    for process in list(getattr(pool, "_processes", {}).values()):
                        process.terminate()
                pool.shutdown(wait=not interrupted, cancel_futures=True)

    def close(self) -> None:
        """Nothing to release: each run's pool is shut down at its end."""


class RayCluster:
    """Chunks as Ray tasks, retried when their worker dies, gathered as they complete.

    Ray starts when first needed: connected to ``address`` when given, else a local cluster of
    ``workers`` CPUs, unless Ray is already initialised (then the caller's instance is used and
    left running). A cluster this object started is shut down by :meth:`close`.

    Parameters
    ----------
    workers : int or None
        The CPUs of a local cluster (all of the machine's when None).
    address : str or None
        A running cluster's address (``"auto"``, ``"ray://host:10001"``...).

    Raises
    ------
    antenna.MissingExtra
        When Ray is not installed (``pip install 'antenna[ray]'``).
    """

    def __init__(self, workers: int | None, address: str | None) -> None:
        self.ray = require("ray", extra="ray", feature="a sweep on Ray")
        self._workers = workers
        self.address = address
        self.started = False

    def _start(self) -> None:
        ray = self.ray
        if ray.is_initialized():
            return
        if self.address is not None:
            ray.init(address=self.address)
        else:
            ray.init(num_cpus=self._workers, include_dashboard=False)
        self.started = True

    @property
    def workers(self) -> int:
        """The cluster's CPUs (Ray is started to count them when ``workers`` was None)."""
        if self._workers is not None:
            return self._workers
        self._start()
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def run(
        self, base_toml: str, experiment: str, options: Mapping[str, Any], chunks: Sequence[Chunk], on_done: OnDone
    ) -> None:
        """Run the chunks on Ray.

        Parameters
        ----------
        base_toml : str
            The base configuration's TOML.
        experiment : str
            The experiment's name.
        options : mapping
            The experiment's options.
        chunks : sequence of tuple
            ``(k, runs)`` of each chunk to run.
        on_done : callable
            Called with ``(k, results)`` as each chunk completes.
        """
        ray = self.ray
        self._start()
        # Retried on a worker's death (max_retries), not on an exception (the chunk catches those).
        remote = ray.remote(max_retries=RAY_RETRIES, num_cpus=1, runtime_env={"env_vars": THREAD_ENV})(sweep_chunk)
        base_ref = ray.put(base_toml)
        pending = {remote.remote(base_ref, experiment, dict(options), runs): (k, runs) for k, runs in chunks}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    k, runs = pending.pop(ref)
                    try:
                        results = ray.get(ref)
                    except ray.exceptions.RayTaskError as error:
                        cause = error.cause if isinstance(getattr(error, "cause", None), BaseException) else error
                        results = failed_rows(runs, error_text(cause))
                    except ray.exceptions.RayError as error:
                        message = f"WorkerDied: chunk {k} failed {RAY_RETRIES + 1} times on Ray ({_span(runs)})"
                        results = failed_rows(runs, f"{message}: {error_text(error)}")
                    on_done(k, results)
        finally:
            for ref in pending:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)

    def close(self) -> None:
        """Shut Ray down when this object started it."""
        if self.started:
            self.ray.shutdown()
            self.started = False


def backend(kind: str, workers: int | None, address: str | None) -> Serial | LocalPool | RayCluster:
    """The backend of a sweep.

    Parameters
    ----------
    kind : str
        ``"local"`` or ``"ray"``.
    workers : int or None
        Processes (local; the machine's CPUs when None, in this process when 1) or a local Ray
        cluster's CPUs.
    address : str or None
        Ray's address.

    Returns
    -------
    Serial, LocalPool or RayCluster
        The backend.

    Raises
    ------
    antenna.InputError
        On an unknown kind, a bad number of workers, or an address without Ray.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise antenna.InputError(f"workers must be a whole number at least 1, got {workers!r}")
    if kind == "ray":
        return RayCluster(workers, address)
    if kind != "local":
        raise antenna.InputError(f"backend must be 'local' or 'ray', got {kind!r}")
    if address is not None:
        raise antenna.InputError("an address is Ray's: pass backend='ray'")
    count = workers if workers is not None else (os.cpu_count() or 1)
    return Serial() if count == 1 else LocalPool(count)
