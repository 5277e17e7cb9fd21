"""Where a study's chunks run: in this process, in a local process pool, or on Dask distributed.

Every study (``basin``, ``noise``, ``sweep``, ``verify``) cuts its work into
*chunks* whose boundaries depend only on the study (:func:`chunk_ranges`,
from a cost estimate), maps a picklable function over them with an
:class:`Executor`, and reduces the results in chunk order. So the result
never depends on the executor or on the number of workers:

* :class:`Serial` (``--jobs 1``): one chunk after the other, here.
* :class:`Pool` (``--jobs N``): a :class:`concurrent.futures.ProcessPoolExecutor`.
* :class:`Dask` (``--scheduler ADDRESS`` or ``HFORCE_SCHEDULER``; ``local``
  starts a ``distributed.LocalCluster``): the chunks are Dask tasks. The
  address is probed first (:func:`~hybridforce.studies.dask_checks.probe_scheduler`,
  :data:`SCHEDULER_TIMEOUT`), and Dask's settings from the environment
  checked (:func:`~hybridforce.studies.dask_checks.check_dask_config`). Dask
  reruns the tasks of a worker that dies; a scheduler without workers for
  :data:`WORKER_TIMEOUT` (none at the start, or the last one lost), or one
  that goes away (or cannot be reached) is a
  :class:`~hybridforce.errors.ClusterError`, never a partial result.

Dask is an optional extra (``pip install 'hybridforce[dask]'``) and is
imported only when a :class:`Dask` executor is made.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from typing import Any

from hybridforce.errors import ClusterError

__all__ = [
    "INSTALL_HINT",
    "MAX_TASKS",
    "SCHEDULER_TIMEOUT",
    "TASK_SECONDS",
    "WORKER_TIMEOUT",
    "Dask",
    "Executor",
    "Pool",
    "Serial",
    "chunk_ranges",
    "code_identity",
    "make_executor",
    "using",
]

#: The target cost of one chunk (s): Dask's overhead per task is 0.2-1 ms, so under 1 %.
TASK_SECONDS = 0.2
#: At most this many chunks per map; past that they grow, so a long study stays a graph Dask handles.
MAX_TASKS = 20_000
#: How to get the optional Dask extra.
INSTALL_HINT = "pip install 'hybridforce[dask]'"
#: Seconds to wait for a scheduler's answer, at each step of the probe and after losing it.
SCHEDULER_TIMEOUT = 5.0
#: Seconds a scheduler may have no worker (at the start, or after losing the last one).
WORKER_TIMEOUT = 30.0

Progress = Callable[[int, int], None]


def chunk_ranges(
    n: int, seconds_each: float, *, target: float = TASK_SECONDS, max_tasks: int = MAX_TASKS
) -> list[tuple[int, int]]:
    """Cut ``n`` items into contiguous chunks of about ``target`` seconds each.

    The chunks depend only on the arguments (the study and its cost estimate),
    never on the executor or the number of workers, so a study reduced in
    chunk order gives the same result everywhere.

    Parameters
    ----------
    n : int
        Items (grid rows, runs, surfaces).
    seconds_each : float
        Estimated cost of one item (s).
    target : float
        Wanted cost of one chunk (s).
    max_tasks : int
        Most chunks returned (chunks grow past ``target`` beyond that).

    Returns
    -------
    list of (int, int)
        ``(start, stop)`` ranges covering ``range(n)`` in order; sizes differ by at most one.
    """
    if n <= 0:
        return []
    ratio = target / seconds_each if seconds_each > 0 else math.inf
    per = max(1, math.ceil(ratio)) if math.isfinite(ratio) else n  # a cost of ~0: one chunk
    count = max(1, min(n, max_tasks, math.ceil(n / per)))
    base, extra = divmod(n, count)
    out, start = [], 0
    for i in range(count):
        stop = start + base + (i < extra)
        out.append((start, stop))
        start = stop
    return out


class Executor:
    """Maps a picklable function over chunks; results in chunk order, progress as chunks complete.

    Use it as a context manager (or call :meth:`close`): a pool or a Dask
    client lives from the first :meth:`map` to the close, across every map of
    one command.
    """

    #: How many chunks can run at once.
    workers: int = 1
    #: A short description, for messages ("1 process", "3 processes", "Dask at tcp://...").
    where: str = "this process"

    def map(
        self,
        fn: Callable[[Any], Any],
        chunks: Sequence[Any],
        progress: Progress | None = None,
        sizes: Sequence[int] | None = None,
    ) -> list:
        """``[fn(c) for c in chunks]``, computed where this executor runs work.

        Parameters
        ----------
        fn : callable
            A module-level (picklable) function of one chunk.
        chunks : sequence
            The chunks (picklable).
        progress : callable, optional
            ``progress(done, total)``, called as chunks complete (in any order).
        sizes : sequence of int, optional
            Items in each chunk: ``done`` and ``total`` then count items, not chunks.

        Returns
        -------
        list
            The results, in the order of ``chunks``.
        """
        raise NotImplementedError

    def close(self) -> None:
        """Release the workers (a no-op when there are none)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Tally:
    """Progress over chunks of given sizes."""

    def __init__(self, progress: Progress | None, chunks: Sequence, sizes: Sequence[int] | None):
        self.progress = progress
        self.sizes = list(sizes) if sizes is not None else [1] * len(chunks)
        if len(self.sizes) != len(chunks):
            raise ValueError(f"sizes: expected {len(chunks)} values, found {len(self.sizes)}")
        self.total = sum(self.sizes)
        self.done = 0

    def __call__(self, i: int) -> None:
        self.done += self.sizes[i]
        if self.progress:
            self.progress(self.done, self.total)


class Serial(Executor):
    """Every chunk in this process, one after the other (``--jobs 1``)."""

    workers = 1
    where = "this process"

    def map(self, fn, chunks, progress=None, sizes=None) -> list:
        tally = _Tally(progress, chunks, sizes)
        out = []
        for i, c in enumerate(chunks):
            out.append(fn(c))
            tally(i)
        return out


class Pool(Executor):
    """A local process pool of ``workers`` processes (``--jobs N``), started at the first map.

    A map of one chunk runs in this process (starting a worker would only add time).
    """

    def __init__(self, workers: int):
        if int(workers) != workers or workers < 1:
            raise ValueError(f"workers: expected a whole number >= 1, found {workers}")
        self.workers = int(workers)
        self.where = f"{self.workers} processes"
        self._pool = None

    def map(self, fn, chunks, progress=None, sizes=None) -> list:
        if len(chunks) <= 1 or self.workers == 1:
            return Serial().map(fn, chunks, progress, sizes)
        from concurrent.futures import ProcessPoolExecutor, as_completed

        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers)
        tally = _Tally(progress, chunks, sizes)
        futures = {self._pool.submit(fn, c): i for i, c in enumerate(chunks)}
        out: list = [None] * len(chunks)
        try:
            for f in as_completed(futures):
                i = futures[f]
                out[i] = f.result()
                tally(i)
        finally:
            for f in futures:
                f.cancel()
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def code_identity() -> str:
    """A fingerprint of this hybridforce: SHA-256 over its module names and source bytes.

    A Dask scheduler or worker that runs other code than the command (another
    version, a stale checkout) would unpickle other functions, or none; the
    :class:`Dask` executor compares this fingerprint with theirs at the start.

    Returns
    -------
    str
        16 hex digits.
    """
    import hashlib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]  # the hybridforce package
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _import_distributed():
    """``distributed``, or a ClusterError saying how to install it (or what in its settings is wrong)."""
    try:
        import distributed
    except ImportError:
        raise ClusterError(f"Dask is not installed (install it with: {INSTALL_HINT})") from None
    except Exception as e:  # Dask reads its settings (DASK_... variables) as it is imported
        raise ClusterError(
            f"expected settings Dask can read, found {_reason(e)}", about=_config_about()
        ) from None
    return distributed


def _reason(e: BaseException) -> str:
    """An exception in one line: its type and the first line of its message."""
    text = str(e).strip()
    return f"{type(e).__name__}: {text.splitlines()[0]}" if text else type(e).__name__


def _config_about() -> str:
    """``Dask configuration (DASK_A, DASK_B)``: the Dask variables set, which a bad setting is among."""
    names = sorted(n for n in os.environ if n.startswith("DASK_"))
    return f"Dask configuration ({', '.join(names)})" if names else "Dask configuration"


class Dask(Executor):
    """Dask distributed: the scheduler at ``address``, or a new LocalCluster (``"local"``).

    Parameters
    ----------
    address : str
        A scheduler address (``tcp://host:8786``, ``host:8786``) or ``"local"``.
    workers : int
        Worker processes of a LocalCluster (one thread each); ignored with an address.
    timeout : float, optional
        Seconds to wait for the scheduler's answer, at each step of the probe
        and after losing it (default :data:`SCHEDULER_TIMEOUT`).
    worker_timeout : float, optional
        Seconds the scheduler may have no worker, at the start or after losing
        the last one, before a ClusterError (default :data:`WORKER_TIMEOUT`).

    Raises
    ------
    ClusterError
        Dask is not installed, its settings in the environment are bad, the
        address is not a scheduler's (nothing there, not Dask, a worker), or
        the scheduler has no worker within ``worker_timeout``.

    Notes
    -----
    Dask's own log messages are silenced in this process: a lost scheduler
    is a ClusterError of one line, not the client's tracebacks.
    """

    def __init__(
        self,
        address: str,
        workers: int | None = None,
        timeout: float | None = None,
        worker_timeout: float | None = None,
    ):
        from hybridforce.studies.dask_checks import check_dask_config, probe_scheduler

        check_dask_config()  # before distributed is imported: it reads some of them
        distributed = _import_distributed()
        import logging

        # the client logs a lost scheduler as tracebacks; a ClusterError says it in one line
        for name in ["distributed", *logging.root.manager.loggerDict]:
            if name.split(".")[0] == "distributed":
                logging.getLogger(name).setLevel(logging.CRITICAL)
        self.address = address
        self._cluster = None
        self.timeout = SCHEDULER_TIMEOUT if timeout is None else float(timeout)
        self.worker_timeout = WORKER_TIMEOUT if worker_timeout is None else float(worker_timeout)
        kw = {"timeout": self.timeout}
        if address != "local":
            try:
                host, port = distributed.comm.get_address_host_port(address)
                if not 0 < port < 65536:
                    raise ValueError(f"port {port} is not in 1..65535")
                if not host:
                    raise ValueError("no host name")
            except ValueError as e:
                raise ClusterError(
                    f"expected 'local' or a scheduler address such as tcp://host:8786, "
                    f"found {address!r} ({e})"
                ) from None
            try:
                kw["security"] = distributed.Security()  # TLS settings, from Dask's configuration
            except Exception as e:
                raise ClusterError(
                    f"expected TLS settings Dask can use, found {_reason(e)}",
                    about=_config_about(),
                ) from None
            probe_scheduler(address, self.timeout, kw["security"])
        try:
            if address == "local":
                n = int(workers or os.cpu_count() or 1)
                self._cluster = distributed.LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                    silence_logs=logging.CRITICAL,
                )  # fmt: skip
                self.client = distributed.Client(self._cluster, set_as_default=False, **kw)
                self.where = f"a local Dask cluster of {n} workers"
            else:
                self.client = distributed.Client(address, set_as_default=False, **kw)
                self.where = f"the Dask scheduler at {address}"
        except (KeyError, TypeError) as e:  # a setting of Dask's that Dask cannot use
            self.close()
            raise ClusterError(
                f"expected settings Dask can use, found {_reason(e)}", about=_config_about()
            ) from None
        except (OSError, TimeoutError, RuntimeError, ValueError) as e:
            self.close()
            if address == "local":
                raise ClusterError(f"cannot start a local Dask cluster ({e})") from None
            raise ClusterError(f"cannot reach the Dask scheduler at {address} ({e})") from None
        self._wait_for_a_worker()
        if address != "local":
            self._check_code()
        self.workers = max(1, len(self._nthreads()))

    def _nthreads(self) -> dict:
        """The scheduler's workers now (address: threads), asked of the scheduler."""
        try:
            return dict(self.client.nthreads())
        except (OSError, TimeoutError) as e:
            raise self._lost(e) from None

    def _wait_for_a_worker(self) -> None:
        """Return once the scheduler has a worker; a ClusterError after ``worker_timeout`` without."""
        if self._nthreads():
            return
        try:
            self.client.wait_for_workers(1, timeout=self.worker_timeout)
        except (TimeoutError, OSError):
            pass
        if not self._nthreads():
            self.close()
            raise ClusterError(
                f"expected the Dask scheduler at {self.address} to have a worker, found none "
                f"within {self.worker_timeout:g} s (start one: dask worker {self.address}; "
                "HFORCE_WORKER_TIMEOUT sets the wait)"
            )

    def _check_code(self) -> None:
        """The scheduler and every worker run this very hybridforce, or a ClusterError."""
        mine = code_identity()
        hint = "install this hybridforce, at the same version, on the scheduler and every worker"
        try:
            theirs = {"the scheduler": self.client.run_on_scheduler(code_identity)}
            theirs.update(self.client.run(code_identity))
        except Exception as e:
            self.close()
            raise ClusterError(
                f"the Dask cluster at {self.address} cannot run this hybridforce "
                f"({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}); {hint}"
            ) from None
        other = [name for name, code in theirs.items() if code != mine]
        if other:
            self.close()
            raise ClusterError(
                f"{other[0]} of the Dask cluster at {self.address} runs other hybridforce code "
                f"than this command ({len(other)} of {len(theirs)} differ); {hint}"
            )

    def map(self, fn, chunks, progress=None, sizes=None) -> list:
        from concurrent.futures import CancelledError

        distributed = _import_distributed()
        tally = _Tally(progress, chunks, sizes)
        if not chunks:
            return []
        try:
            futures = self.client.map(fn, list(chunks), pure=False)
        except (OSError, TimeoutError, CancelledError) as e:
            raise self._lost(e) from None
        index = {f.key: i for i, f in enumerate(futures)}
        out: list = [None] * len(chunks)
        try:
            for f in self._as_completed(distributed.as_completed(futures, loop=self.client.loop)):
                # a cancelled future is the lost scheduler: never a result (nor a partial one)
                if f.cancelled():
                    raise CancelledError(f"task {f.key} was cancelled")
                i = index[f.key]
                out[i] = f.result()
                f.release()
                tally(i)
        except (CancelledError, OSError, TimeoutError) as e:
            raise self._lost(e) from None
        except distributed.KilledWorker as e:
            raise ClusterError(
                f"a task of the study killed every worker it ran on ({e}); no result was printed"
            ) from None
        except RuntimeError as e:
            if "deserializ" not in str(e):
                raise
            raise ClusterError(
                f"the Dask cluster at {self.address} cannot unpickle the study "
                f"({str(e).splitlines()[0]}); install this hybridforce, at the same version, "
                "on the scheduler and every worker"
            ) from None
        except ImportError as e:
            raise ClusterError(
                f"a Dask worker cannot import what the study needs ({e}); install this "
                f"hybridforce, at the same version, on every worker ({INSTALL_HINT})"
            ) from None
        finally:
            for f in futures:
                f.release()
        return out

    def _as_completed(self, ready, poll: float = 0.1, check: float = 1.0):
        """``ready``'s futures as they complete, while the scheduler has a worker to run them.

        Dask reruns a lost worker's tasks on the others; with none left, they
        would wait for ever. Once a second without a result, this asks the
        scheduler for its workers: none for ``worker_timeout`` is a ClusterError.
        """
        alone_since = None
        last_check = time.monotonic()
        while not ready.is_empty():
            if ready.has_ready():
                yield next(ready)
                continue
            time.sleep(poll)
            now = time.monotonic()
            if now - last_check < check:
                continue
            last_check = now
            if self._nthreads():
                alone_since = None
            elif alone_since is None:
                alone_since = now
            elif now - alone_since >= self.worker_timeout:
                raise ClusterError(
                    f"the Dask scheduler at {self.address} lost its last worker during the "
                    f"study and none joined within {self.worker_timeout:g} s (HFORCE_WORKER_TIMEOUT "
                    "sets the wait); no result was printed"
                )

    def _lost(self, e: BaseException) -> ClusterError:
        reason = str(e).strip() or type(e).__name__
        return ClusterError(
            f"lost the Dask scheduler at {self.address} before the study finished ({reason}); "
            "no result was printed"
        )

    def close(self) -> None:
        client, cluster = getattr(self, "client", None), self._cluster
        self._cluster = None
        if client is not None:
            try:
                client.close(timeout=5)
            except Exception:
                pass
            self.client = None
        if cluster is not None:
            try:
                cluster.close(timeout=10)
            except Exception:
                pass


def make_executor(
    jobs: int = 1,
    scheduler: str | None = None,
    timeout: float | None = None,
    worker_timeout: float | None = None,
) -> Executor:
    """The executor of ``--jobs`` and ``--scheduler``.

    Parameters
    ----------
    jobs : int
        Local worker processes (1: this process); with ``scheduler="local"``,
        the LocalCluster's workers (1 means one per core).
    scheduler : str, optional
        A Dask scheduler address or ``"local"``; None or ``""``: no Dask.
    timeout : float, optional
        With a scheduler: seconds to wait for its answer (:data:`SCHEDULER_TIMEOUT`).
    worker_timeout : float, optional
        With a scheduler: seconds it may have no worker (:data:`WORKER_TIMEOUT`).

    Returns
    -------
    Executor
    """
    if scheduler:
        return Dask(
            scheduler, workers=jobs if jobs > 1 else None, timeout=timeout,
            worker_timeout=worker_timeout,
        )  # fmt: skip
    return Pool(jobs) if jobs > 1 else Serial()


def using(executor: Executor | None = None, jobs: int = 1):
    """A context manager for a study: ``executor`` as given (left open), or one for ``jobs``.

    Parameters
    ----------
    executor : Executor, optional
        The caller's executor; the caller closes it.
    jobs : int
        Without ``executor``: local worker processes, closed on exit.

    Returns
    -------
    context manager yielding an Executor
    """
    return nullcontext(executor) if executor is not None else make_executor(jobs)
