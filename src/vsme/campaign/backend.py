"""Where chunks run: in this process (on one numba thread or several), or on a Dask cluster.

All three run the same pure :func:`~vsme.campaign.worker.compute_chunk` and hand
back results as they finish (any order); callers write them by seek-id range, so
the outcome does not depend on the backend. At most a bounded window of tasks is in
flight, which bounds memory to a few chunks whatever the campaign size.

* :class:`InProcess` (``--workers 1``): no start-up cost, one numba thread.
* :class:`LocalThreads` (``--workers N``): N threads of this process, each computing
  its own chunk on one numba thread while the caller writes what came back. Worker processes
  cost more than the engine's time could spare: each started, imported vsme, loaded
  the kernels (1.7 to 2.6 CPU-seconds each on the 2-core reference machine) and
  pickled its results back, and each held its own copy of the libraries.
* :class:`DaskCluster` (``--scheduler ADDRESS``): an existing ``distributed``
  cluster; results travel back to this process, which alone writes to ``--out``
  (workers need no shared file system). The address is checked first
  (:func:`check_scheduler_address`), then the scheduler is asked who it is within
  ``--scheduler-timeout`` seconds, so a garbage or unreachable address fails in
  that time with one line; a scheduler lost mid-run ends the run with one
  :class:`~vsme.SimulationError` (the chunks written so far stay, for ``--resume``).
"""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from .._errors import ParameterError, SimulationError
from .._validate import as_float, clip, shorten

__all__ = ["Backend", "InProcess", "LocalThreads", "DaskCluster", "make_backend", "check_scheduler_address",
           "DEFAULT_SCHEDULER_TIMEOUT", "MAX_SCHEDULER_TIMEOUT", "MAX_WORKERS"]

#: Default ``--scheduler-timeout`` (s): connecting to the scheduler and, mid-run,
#: how long a lost connection may take to come back.
DEFAULT_SCHEDULER_TIMEOUT = 5.0
#: Largest ``--scheduler-timeout`` (s).
MAX_SCHEDULER_TIMEOUT = 600.0
#: Most local workers (``--workers``: numba threads of this process).
MAX_WORKERS = 256
_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
_HOSTPORT = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(\d{1,5})$")


class Backend:
    """Runs ``fn(task)`` for a stream of tasks; yields results as they complete."""

    name = "backend"
    workers = 1

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:  # pragma: no cover
        """Run ``fn`` on every task, yielding results as they finish (in any order)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release workers or connections."""

    def __enter__(self) -> "Backend":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def describe(self) -> dict[str, Any]:
        """The backend's name and worker count, for the campaign manifest."""
        return {"backend": self.name, "workers": self.workers}


class InProcess(Backend):
    """Run every task here, in order."""

    name = "in-process"

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Run the tasks one after the other in this process."""
        for t in tasks:
            yield fn(t)


class LocalThreads(Backend):
    """``workers`` cores of this process: ``workers`` threads, each computing its own chunk
    on one numba thread, as worker processes would, without their start-up.

    Nothing is started, imported, compiled or loaded per worker, and no result is
    pickled: the engine's kernels release the GIL. The rows are those of any other
    backend (every row is a pure function of its task). When numba's threading layer
    does not let threads launch kernels at once
    (:func:`~vsme.campaign.worker.kernels_concurrent`: the ``workqueue`` layer), one
    thread computes each chunk on ``workers`` numba threads instead (the engine's lane
    blocks in parallel). More ``workers`` than numba has threads (``NUMBA_NUM_THREADS``,
    default one per CPU) then run on the threads numba has.
    """

    name = "threads"

    def __init__(self, workers: int) -> None:
        from concurrent.futures import ThreadPoolExecutor

        from .worker import kernels_concurrent

        self.workers = workers
        self.concurrent = kernels_concurrent()
        self._threads = workers if self.concurrent else 1
        self._pool = ThreadPoolExecutor(max_workers=self._threads, thread_name_prefix="vsme-chunk")

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Run the tasks on the threads, two per thread in flight, yielding results as they finish."""
        import dataclasses
        from concurrent.futures import FIRST_COMPLETED, wait

        from .worker import ChunkTask

        per_task = 1 if self.concurrent else self.workers
        it = iter(tasks)
        pending: set[Any] = set()
        try:
            while True:
                while len(pending) < 2 * self._threads:
                    try:
                        task = next(it)
                    except StopIteration:
                        break
                    if isinstance(task, ChunkTask):
                        task = dataclasses.replace(task, threads=per_task)
                    pending.add(self._pool.submit(fn, task))
                if not pending:
                    return
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield f.result()
        finally:
            for f in pending:
                f.cancel()

    def close(self) -> None:
        """Wait for the tasks that are running (a kernel call cannot be interrupted) and stop the threads."""
        self._pool.shutdown(wait=True, cancel_futures=True)


def check_scheduler_address(address: Any) -> str:
    """Check a Dask scheduler address without connecting: ``SCHEME://HOST:PORT`` with a
    scheme of ``distributed`` (tcp, tls, ws, wss, ucx) and a port in 1..65535, or an
    ``inproc://`` address; returns it.

    Raises
    ------
    ParameterError
        Naming ``--scheduler``.

    Examples
    --------
    >>> check_scheduler_address("tcp://127.0.0.1:8786")
    'tcp://127.0.0.1:8786'
    """
    if not isinstance(address, str) or not address or len(address) > 300 or not address.isprintable():
        raise ParameterError("--scheduler", f"expected an address like tcp://HOST:PORT, got {shorten(address)}")
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in _SCHEMES:
        raise ParameterError(
            "--scheduler",
            f"expected an address like tcp://HOST:PORT (schemes: {', '.join(_SCHEMES)}), got {shorten(address)}",
        )
    if scheme == "inproc":
        if not rest:
            raise ParameterError("--scheduler", f"an inproc:// address needs a name, got {shorten(address)}")
        return address
    m = _HOSTPORT.match(rest)
    if not m or not 1 <= int(m.group(2)) <= 65535:
        raise ParameterError("--scheduler", f"expected {scheme}://HOST:PORT with a port in 1..65535, got "
                                            f"{shorten(address)}")
    return address


async def _identify(address: str, timeout: float) -> Any:  # asyncio is imported by the caller
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def _probe(address: str, timeout: float) -> None:
    """Ask the scheduler at ``address`` who it is, in a thread of its own, within ``timeout`` s."""
    import asyncio
    import concurrent.futures

    async def bounded() -> Any:
        return await asyncio.wait_for(_identify(address, timeout), timeout)

    ex = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="vsme-probe")
    try:
        reply = ex.submit(asyncio.run, bounded()).result(timeout + 5.0)
    except Exception as exc:  # noqa: BLE001 - any failure to talk to it means "cannot use it"
        if isinstance(exc, (TimeoutError, concurrent.futures.TimeoutError)):
            why = "no answer"
        elif isinstance(exc, (MemoryError, ValueError, TypeError, KeyError)):
            why = "it answered, but not in the Dask protocol"
        else:
            why = f"{type(exc).__name__}: {clip(str(exc), 80)}"
        raise ParameterError("--scheduler", f"cannot reach a Dask scheduler at {shorten(address)} within {timeout:g} s "
                                            f"({why}); check the address or raise --scheduler-timeout") from None
    finally:
        ex.shutdown(wait=False)
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise ParameterError("--scheduler", f"{shorten(address)} answered but is not a Dask scheduler")


def _quiet_distributed() -> dict[str, int]:
    """Silence the ``distributed`` loggers (each has its own level and handler); returns their levels."""
    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    saved = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 1)
    return saved


def _restore(levels: dict[str, int]) -> None:
    for n, level in levels.items():
        logging.getLogger(n).setLevel(level)


def _lost(exc: BaseException) -> bool:
    """True for the exceptions a lost scheduler or worker gives (not a task's own error)."""
    import asyncio
    import concurrent.futures

    from distributed import KilledWorker
    from distributed.comm.core import CommClosedError

    return isinstance(exc, (concurrent.futures.CancelledError, asyncio.CancelledError, CommClosedError, TimeoutError,
                            KilledWorker, ConnectionError))


class DaskCluster(Backend):
    """Tasks on an existing ``distributed`` scheduler.

    Parameters
    ----------
    address : str
        The scheduler (:func:`check_scheduler_address`).
    timeout : float
        Seconds to connect, and for a lost connection to come back mid-run.
    """

    name = "dask"

    def __init__(self, address: str, timeout: float = DEFAULT_SCHEDULER_TIMEOUT) -> None:
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - dask is a dependency
            raise SimulationError(f"--scheduler needs dask.distributed ({exc})") from None
        self.address = check_scheduler_address(address)
        self.timeout = as_float(timeout, "--scheduler-timeout", lo=0.0, lo_open=True, hi=MAX_SCHEDULER_TIMEOUT)
        _probe(self.address, self.timeout)
        # the client's own log lines (reconnects, lost connections) are replaced by one error line
        self._levels = _quiet_distributed()
        try:
            self._client = Client(self.address, timeout=f"{self.timeout}s", set_as_default=False)
            info = self._client.scheduler_info()
        except Exception as exc:  # noqa: BLE001 - the probe passed; any failure now is the same "cannot use it"
            _restore(self._levels)
            raise ParameterError("--scheduler", f"cannot connect to {shorten(self.address)} within {self.timeout:g} s "
                                                f"({type(exc).__name__}: {clip(str(exc), 80)})") from None
        self.workers = max(1, sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values()))

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Run the tasks on the Dask cluster, a bounded window in flight, as they finish."""
        from distributed import as_completed

        it = iter(tasks)
        window = 2 * self.workers
        futures = []
        ac = None
        try:
            for t in it:
                futures.append(self._client.submit(fn, t, pure=False))
                if len(futures) >= window:
                    break
            ac = as_completed(futures, loop=self._client.loop)
            for f in ac:
                res = f.result()
                f.release()
                try:
                    ac.add(self._client.submit(fn, next(it), pure=False))
                except StopIteration:
                    pass
                yield res
        except BaseException as exc:
            if not _lost(exc):
                raise
            raise SimulationError(f"--scheduler: lost the Dask cluster at {shorten(self.address)} mid-run "
                                  f"({type(exc).__name__}); the chunks written so far are kept: rerun with --resume "
                                  "to continue") from None
        finally:
            for f in list(ac.futures) if ac is not None else futures:
                try:
                    f.cancel()
                except Exception:  # noqa: BLE001, S110 - a lost client cannot cancel; nothing is left to do
                    pass

    def close(self) -> None:
        """Close the client (a scheduler already gone is not an error)."""
        try:
            self._client.close(timeout=self.timeout)
        except Exception:  # noqa: BLE001, S110 - closing a client whose scheduler is gone may fail; it holds nothing
            pass
        finally:
            _restore(self._levels)

    def describe(self) -> dict[str, Any]:
        """The backend's name, worker count and scheduler address, for the manifest."""
        return {"backend": self.name, "workers": self.workers, "scheduler": self.address}


def make_backend(workers: int | None, scheduler: str | None,
                 scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT) -> Backend:
    """The backend for ``--workers`` / ``--scheduler`` (mutually exclusive).

    ``workers=None`` without a scheduler: one worker per CPU (``os.cpu_count()``).
    ``scheduler_timeout`` (s) bounds the connection to a scheduler.
    """
    if scheduler is not None:
        if workers is not None:
            raise ParameterError("--workers", "cannot be combined with --scheduler (the cluster decides the workers)")
        return DaskCluster(scheduler, scheduler_timeout)
    if workers is None:
        workers = os.cpu_count() or 1
    if not 1 <= workers <= MAX_WORKERS:
        raise ParameterError("--workers", f"must be in 1 .. {MAX_WORKERS}, got {shorten(workers)}")
    return InProcess() if workers == 1 else LocalThreads(workers)
