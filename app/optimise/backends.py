"""Where tasks run: a local process pool (the default, no extra install) or Ray (``pip install
-e '.[cluster]'``), behind one :class:`Backend` protocol.

``backend.map(fn, tasks)`` calls ``fn(*task)`` for every task and returns the results in task
order, whatever order they finish in (determinism: the optimiser and the runner sort nothing
themselves). ``fn`` must be a module-level function and the tasks plain picklable values.
``on_done(index, result)`` is called in the main process as each task finishes; a task may call
:func:`report_progress` (key, fraction) from inside the worker: the local pool forwards it to
``on_progress``; on Ray it is a no-op (Ray reports tasks as they finish only).

Local pool: ``workers`` spawned processes (``multiprocessing`` "spawn": a fresh interpreter, no
forked PyBullet or OMPL state) that ignore SIGINT, so the main process stops them itself. On any
exception in ``map`` (an interrupt included) the pool is terminated and joined.

A worker that dies (killed, out of memory, a crash inside PyBullet or OMPL) takes its task with
it. On ``multiprocessing.Pool`` (used until 2026-12-24) ``map`` then waited forever: the pool
replaces the process but never finishes that task, and its ``terminate`` can block for good on
a queue lock the dead worker held. The pool is a ``concurrent.futures.ProcessPoolExecutor``,
which fails every unfinished task with ``BrokenProcessPool`` and kills its other workers; the
tasks not yet finished then run again on a fresh pool of the same size (a single death, an OOM
kill or a stray signal, blames no task and costs no parallelism), and if a worker dies there
too, the ones still unfinished run one at a time on a one-worker pool, so a death names its
task. That task's result is ``on_lost(index, reason)``, or without
``on_lost`` ``map`` raises :class:`WorkerLost` once the others are done. The runner reports the
scenario as crashed; the optimiser stops with the message (its last finished generation is
checkpointed: ``--resume``). Ray retries a task whose worker died itself
(``WorkerCrashedError`` after its retries goes the same way).

Ray: ``RayBackend(address=None, cpus=N)`` starts a local Ray with N CPUs (no dashboard) and shuts
it down in :meth:`close`; ``address="host:port"`` (or ``"ray://host:port"``, or ``"auto"``) joins
an existing cluster, whose nodes must have this package installed. The address is checked
with a TCP connection first (``CONNECT_TIMEOUT``): an unreachable one is an ``InvalidArgument``
in about that time instead of Ray's long retry. A local Ray's workers import the code of this
checkout (its root goes first on their ``PYTHONPATH``). Interrupted ``map`` calls cancel the
outstanding tasks.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import Any, Protocol

from app.errors import Interrupted, InvalidArgument, WorkerLost

#: Seconds to wait for a TCP connection to a Ray address before giving up.
CONNECT_TIMEOUT = 3.0
#: Worker processes allowed on one machine.
MAX_WORKERS = 64
#: Root of this checkout: Ray's local workers import app/, planner/, sim/ from here.
ROOT = Path(__file__).resolve().parents[2]
#: Why a task whose worker died has no result.
LOST = "its worker process died (killed or crashed) while running it"


def _on_signal(signum: int, _frame) -> None:  # noqa: ANN001 - a frame object
    # A second signal must not interrupt the clean-up of the first.
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    raise Interrupted(signum)


@contextmanager
def interruptible():
    """SIGINT and SIGTERM raise ``Interrupted`` inside the block (main thread only): a
    backend's ``map`` then stops its workers (or cancels its Ray tasks) and re-raises."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


@contextmanager
def _deferred_signals() -> Iterator[list[int]]:
    """Inside ``interruptible()``: SIGINT/SIGTERM are only recorded in the yielded list, for
    code that must not be interrupted mid-call (an exception raised inside Ray's Cython
    ``wait`` surfaces as a ``SystemError``); the caller checks the list and raises."""
    got: list[int] = []
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not _on_signal
    ):
        yield got
        return

    def record(signum: int, _frame) -> None:  # noqa: ANN001 - a frame object
        got.append(signum)

    old = {s: signal.signal(s, record) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield got
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        if got:
            _on_signal(got[0], None)


class BackendKind(StrEnum):
    LOCAL = "local"
    RAY = "ray"


class Backend(Protocol):
    """Runs ``fn(*task)`` for every task; results in task order."""

    kind: BackendKind
    workers: int

    def map(
        self,
        fn: Callable[..., Any],
        tasks: Sequence[tuple],
        *,
        on_done: Callable[[int, Any], None] | None = None,
        on_progress: Callable[[str, float], None] | None = None,
        on_lost: Callable[[int, str], Any] | None = None,
    ) -> list: ...

    def close(self) -> None: ...


_progress_queue = None  # a local worker's queue of (key, fraction)


def report_progress(key: str, fraction: float) -> None:
    """From inside a task: tell the main process how far ``key`` is (local pool only)."""
    if _progress_queue is not None:
        _progress_queue.put((key, fraction))


def _init_worker(progress_queue) -> None:  # noqa: ANN001 - a multiprocessing queue
    """Pool initializer: keep the progress queue; leave SIGINT to the main process, which stops
    the workers itself."""
    global _progress_queue
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _progress_queue = progress_queue


def _drain(progress_queue, on_progress) -> None:  # noqa: ANN001 - a multiprocessing queue
    while True:
        try:
            key, frac = progress_queue.get_nowait()
        except queue.Empty:
            return
        if on_progress is not None:
            on_progress(key, frac)


class LocalPool:
    """``workers`` spawned processes on this machine, started at the first ``map`` and kept for
    the next ones until :meth:`close` (a generation after another pays no start-up)."""

    kind = BackendKind.LOCAL

    def __init__(self, workers: int | None = None) -> None:
        n = workers or os.cpu_count() or 1
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_WORKERS:
            raise InvalidArgument(f"workers must be an integer in 1..{MAX_WORKERS}, got {n!r}")
        self.workers = n
        self._pool: ProcessPoolExecutor | None = None
        self._queue = None

    def _start(self, workers: int | None = None) -> None:
        ctx = multiprocessing.get_context("spawn")
        self._queue = ctx.Queue()
        self._queue.cancel_join_thread()  # the main process only reads
        n = workers or self.workers
        self._pool = ProcessPoolExecutor(
            n, mp_context=ctx, initializer=_init_worker, initargs=(self._queue,)
        )

    def map(self, fn, tasks, *, on_done=None, on_progress=None, on_lost=None) -> list:  # noqa: ANN001
        if not tasks:
            return []
        results: dict[int, Any] = {}
        try:
            if self._pool is None:
                self._start()
            left = self._run(
                fn, tasks, range(len(tasks)), results, on_done=on_done, on_progress=on_progress
            )
            if left:  # a worker died: the rest again on a fresh pool (one death names nobody)
                self._stop(terminate=True)
                self._start()
                left = self._run(fn, tasks, left, results, on_done=on_done, on_progress=on_progress)
            if left:  # it died again: one at a time, so that a death names its task
                self._stop(terminate=True)
                lost = []
                for i in left:
                    if self._pool is None:
                        self._start(1)
                    if self._run(fn, tasks, [i], results, on_done=on_done, on_progress=on_progress):
                        self._stop(terminate=True)
                        lost.append(i)
                        if on_lost is not None:
                            results[i] = on_lost(i, LOST)
                self._stop(terminate=True)  # the next map starts ``workers`` again
                if lost and on_lost is None:
                    raise WorkerLost(f"task {lost[0] + 1} of {len(tasks)}: {LOST}")
        except BaseException:  # Ctrl-C and SIGTERM too: no worker outlives the map, re-raised
            self._stop(terminate=True)
            raise
        return [results[i] for i in range(len(tasks))]

    def _run(self, fn, tasks, which, results, *, on_done, on_progress) -> list[int]:  # noqa: ANN001
        """Run tasks ``which`` into ``results``; the unfinished ones if a worker died (the
        executor then fails every unfinished task with ``BrokenProcessPool``)."""
        pending = {i: self._pool.submit(fn, *tasks[i]) for i in which}
        while pending:
            _drain(self._queue, on_progress)
            for i, f in list(pending.items()):
                if f.done():
                    if isinstance(f.exception(), BrokenProcessPool):
                        return sorted(pending)
                    del pending[i]
                    results[i] = f.result()  # a task's own exception propagates
                    if on_done is not None:
                        on_done(i, results[i])
            time.sleep(0.02)
        _drain(self._queue, on_progress)
        return []

    def _stop(self, terminate: bool) -> None:
        pool, q = self._pool, self._queue
        self._pool = self._queue = None
        if pool is None:
            return
        if terminate:  # kill the workers: a task may run for minutes; then reap them
            for proc in list(pool._processes.values()):
                proc.kill()
        pool.shutdown(wait=True, cancel_futures=True)
        q.close()

    def close(self) -> None:
        """Let the workers finish and join them."""
        self._stop(terminate=False)


def check_address(address: str) -> None:
    """Raise ``InvalidArgument`` unless a TCP connection to ``address`` ("host:port" or
    "ray://host:port") opens within ``CONNECT_TIMEOUT``; "auto" is left to Ray."""
    if address == "auto":
        return
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InvalidArgument(f"--address must be host:port or ray://host:port, got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT):
            pass
    except OSError as e:
        raise InvalidArgument(
            f"cannot reach a Ray cluster at {address}: {e.strerror or e} "
            f"(within {CONNECT_TIMEOUT:g} s)"
        ) from None
    if not address.startswith("ray://"):
        _ask_gcs(hostport, address)


#: The GCS probe, run in a child process (``_ask_gcs``): exit 0 when a Ray GCS answered, 3 with
#: the reason on stdout when it refused; a C++ abort of Ray's client ends the child, not us.
_GCS_PROBE = """
import sys
from ray._raylet import InnerGcsClient
from ray.exceptions import RpcError
try:
    InnerGcsClient.standalone(sys.argv[1], None, int(sys.argv[2]))
except (RpcError, ConnectionError, TimeoutError) as e:
    print(str(e)[:80])
    sys.exit(3)
"""
#: Seconds the probe's child may take beyond CONNECT_TIMEOUT: importing ray, and Ray's own
#: 5 s connection and 5 s pub-sub waits, which it takes whatever timeout it is given.
GCS_PROBE_SLACK = 20.0


def _ask_gcs(hostport: str, address: str) -> None:
    """Fetch the cluster id from the Ray GCS at ``hostport``: a port that accepts connections
    but is no Ray head (a proxy, another server) is refused here instead of after
    ``ray.init``'s retries (20-40 s). Uses ray's ``InnerGcsClient.standalone`` (ray 2.61;
    LIBRARY_NOTES.md pins the version) in a child process: where Ray's client runs with token
    authentication on and has no token (measured 2026-12-23 with ray 2.61.0 from the registry:
    ``get_authentication_mode()`` is TOKEN with no RAY_AUTH_MODE set), that call aborts the
    whole process from C++ ("Check failed: has_token"), which must not end the CLI or a test
    run; the child's status and output say which case it was."""
    import subprocess

    ms = str(int(1000 * CONNECT_TIMEOUT))
    try:
        r = subprocess.run(
            [sys.executable, "-c", _GCS_PROBE, hostport, ms],
            capture_output=True, text=True, timeout=CONNECT_TIMEOUT + GCS_PROBE_SLACK,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        raise InvalidArgument(
            f"cannot reach a Ray cluster at {address}: no Ray head answered within "
            f"{CONNECT_TIMEOUT + GCS_PROBE_SLACK:g} s"
        ) from None
    if r.returncode == 0:
        return
    if r.returncode == 3:
        why = r.stdout.strip()
    elif "token" in r.stderr.lower():
        why = (
            "Ray's client has token authentication on and no token (RAY_AUTH_MODE, "
            "~/.ray/auth_token; `ray get-auth-token` on the head node)"
        )
    else:
        last = (r.stderr.strip().splitlines() or ["no output"])[-1]
        why = f"Ray's client ended with status {r.returncode}: {last[:80]}"
    raise InvalidArgument(
        f"cannot reach a Ray cluster at {address}: no Ray head answers there ({why})"
    )


def _init_ray(ray, **kw) -> None:  # noqa: ANN001 - the ray module
    """``ray.init(**kw)`` that a signal cannot break: inside ``interruptible()`` a SIGINT or
    SIGTERM during start-up waits for ``ray.init`` to return (interrupted inside it, the process
    later died of a segmentation fault, or left Ray's agents running, orphaned), and Ray's own
    SIGTERM handler, which ``ray.init`` installs (``sys.exit(signum)``: exit status 15, no
    message), is replaced by the project's again. Either way the Ray just started is shut down
    and ``Interrupted`` raised."""
    import ray._private.utils as ray_utils

    own = ray_utils.set_sigterm_handler
    try:
        with _deferred_signals():
            # ray.init (and its node) put their handler in through this function (ray 2.61):
            # a SIGTERM it caught inside ray.init was lost, and the run went on to its end
            ray_utils.set_sigterm_handler = lambda _handler: None
            try:
                ray.init(include_dashboard=False, log_to_driver=False, **kw)
            except SystemExit as e:  # Ray's SIGTERM handler ran inside ray.init all the same
                if e.code != signal.SIGTERM:
                    raise
                raise Interrupted(signal.SIGTERM) from None
            finally:
                ray_utils.set_sigterm_handler = own
    except BaseException:
        if ray.is_initialized():
            ray.shutdown()
        raise


class RayBackend:
    """Tasks as Ray tasks: a local Ray with ``cpus`` CPUs, or the cluster at ``address``."""

    kind = BackendKind.RAY

    def __init__(self, address: str | None = None, cpus: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise InvalidArgument("--backend ray needs ray: pip install -e '.[cluster]'") from None
        if cpus is not None and (isinstance(cpus, bool) or not 1 <= cpus <= MAX_WORKERS):
            raise InvalidArgument(f"cpus must be an integer in 1..{MAX_WORKERS}, got {cpus!r}")
        self._ray = ray
        if address is not None:
            check_address(address)
        self._own = not ray.is_initialized()
        if self._own:
            path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
            local = {"num_cpus": cpus or os.cpu_count() or 1,
                     "runtime_env": {"env_vars": {"PYTHONPATH": path}}}  # fmt: skip
            if address is None:  # Ray 2.61 has no setting that binds them to 127.0.0.1
                print(
                    "playground: a local Ray's GCS and raylet listen on every network "
                    "interface while it runs (the local pool opens no port)",
                    file=sys.stderr,
                )
            try:
                _init_ray(ray, **({"address": address} if address is not None else local))
            except ConnectionError as e:
                raise InvalidArgument(f"cannot join the Ray cluster at {address}: {e}") from None
        self.workers = int(ray.cluster_resources().get("CPU", 1))
        self._remote: dict = {}

    def map(self, fn, tasks, *, on_done=None, on_progress=None, on_lost=None) -> list:  # noqa: ANN001
        ray = self._ray
        remote = self._remote.setdefault(fn, ray.remote(fn))
        refs = [remote.remote(*t) for t in tasks]
        index = {r.hex(): i for i, r in enumerate(refs)}
        results: list = [None] * len(refs)
        waiting = list(refs)
        try:
            with _deferred_signals() as signals:
                while waiting and not signals:
                    ready, waiting = ray.wait(waiting, num_returns=1, timeout=0.2)
                    self._collect(ready, index, results, on_done, on_lost)
        except BaseException:  # Ctrl-C and SIGTERM too: no task outlives the map, re-raised
            for r in waiting:
                ray.cancel(r, force=True)
            raise
        return results

    def _collect(self, ready, index, results, on_done, on_lost) -> None:  # noqa: ANN001
        for r in ready:
            i = index[r.hex()]
            try:
                results[i] = self._ray.get(r)
            except self._ray.exceptions.WorkerCrashedError:  # after Ray's own retries
                if on_lost is None:
                    raise WorkerLost(f"task {i + 1} of {len(index)}: {LOST}") from None
                results[i] = on_lost(i, LOST)
            if on_done is not None:
                on_done(i, results[i])

    def close(self) -> None:
        """Shut down the Ray this backend started (a joined cluster keeps running)."""
        if self._own and self._ray.is_initialized():
            self._ray.shutdown()


def make_backend(kind: str, *, workers: int | None = None, address: str | None = None) -> Backend:
    """The backend named ``kind`` ("local" or "ray"); ``workers`` processes or Ray CPUs."""
    match kind:
        case BackendKind.LOCAL:
            if address is not None:
                raise InvalidArgument("--address joins a Ray cluster: use it with --backend ray")
            return LocalPool(workers)
        case BackendKind.RAY:
            return RayBackend(address=address, cpus=workers)
    raise InvalidArgument(f"unknown backend {kind!r}; one of {', '.join(BackendKind)}")
