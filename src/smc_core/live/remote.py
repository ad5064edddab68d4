"""Live runs in worker processes: a `RemoteRun` is used as a LiveRun is, its LiveRun lives elsewhere.

A server's runs share one interpreter, whose lock lets one of its threads run Python at a time: with
a private run per student, the simulations, their logs, plot windows and metrics (about two thirds
of a private run's cost, docs/performance.md) leave the interpreter the pages are served from for
`RunWorkers`' processes, which the other cores run.

    pool = RunWorkers(2)                       # two worker processes, started at once
    run = pool.run(settings, model, plot_hz=5).start()
    run.submit(Play()); run.snapshot(); run.events(); run.export_csv(); run.stop()

`RemoteRun` has the interface of `LiveRun` (`Run`): commands in, snapshots and events out, and the
few calls that answer (the logs, their CSV, a zoom's detail windows), which wait for the worker's
reply. Each worker process holds several LiveRuns (a run goes to the one with the fewest); it sends
every snapshot its runs publish, as they publish it, with what did not change since the run's
previous one (the plot windows, redrawn 5 times a second against 20 snapshots, the path, the
settings) left out and taken from that one here, so that the views see the same objects as long
as they are the same.

A worker process that ends (killed, out of memory) leaves its runs in the "error" status with a
sentence that says so; the next command to such a run (Reset) starts it over, with its last
settings, on a worker that lives. One that stops answering without ending (SIGSTOP, a stopped
container, a debugger, a swap storm) is declared lost after HEARTBEAT seconds of silence: killed,
and its runs told as for a crash. Nothing the server does waits on a worker longer than that:
commands are queued for a thread per worker that writes them (a worker that does not read cannot
block the caller), and a call's reply is awaited at most HEARTBEAT + BEAT once its worker falls
silent.
Nothing here imports a GUI toolkit.

The messages are tuples over one duplex pipe per worker, each payload pickled on its own, so that
one the worker cannot read (a model whose URDF went away) fails only its own run:

    to the worker     ("open", id, (settings, model, options)), ("submit", id, command),
                      ("call", id, (ticket, name, args)), ("close", id, None)
    from the worker   ("snapshot", id, thinned), ("events", id, [LiveEvent]),
                      ("reply", ticket, (ok, value)), ("failed", id, message), ("beat", 0, None)
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import multiprocessing
import pickle
import threading
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from ..errors import WorkersLost
from ..log import RunLog
from ..model import RobotModel
from ..simulation import SimConfig
from ..workers import cores
from .commands import ChangeRobot, Command, LiveSettings
from .run import LiveRun
from .snapshots import LiveEvent, LiveSnapshot, Publications, drained, robot_key

log = logging.getLogger(__name__)

_SPAWN = multiprocessing.get_context("spawn")  # (the server's threads are not forked)

IDLE = 0.1
"""The longest a worker's sender waits for a publication before it looks for its runs' events
anyway [s] (it sends each snapshot as its run publishes it; an event nearly always comes with one)."""
CALL_TIMEOUT = 120.0
"""How long a call (the logs, their CSV) waits for the answer of a worker that is alive [s] (one
that falls silent fails its calls after HEARTBEAT)."""
HEARTBEAT = 5.0
"""The longest a started worker process may stay silent [s]: it sends a snapshot at each of its
runs' publications and a beat every BEAT when it has nothing else to send, so one silent this long
is stopped or starved, not busy. It is declared lost: killed, its runs told (status "error", as for
a crash), the calls waiting on it answered with WorkersLost."""
BEAT = HEARTBEAT / 5
"""How often a worker process with nothing else to send says it is alive, and how often the server
looks for a silent one [s]."""
STARTUP = 60.0
"""How long a new worker process may take to say its first word [s] (a spawned interpreter imports
numpy, pinocchio and this package first: seconds, more on a loaded machine)."""
CALLS = frozenset({"export_logs", "export_csv", "detail_windows", "configs", "pushing"})
"""What a RemoteRun may ask its worker's LiveRun."""
LOST = "the worker process that ran this simulation ended ({why}); press Reset to start the run over"
SILENT = "it did not answer for {seconds:.0f} s"


def default_processes() -> int:
    """One worker process per core: on 2 cores, 2 workers held 10 private runs at 1x where 1 held 8
    (one interpreter's threads pace their runs worse as they contend for its lock)."""
    return cores()


class _Same:
    """Stands in a thinned snapshot for a field equal to the same run's previous one."""


_THIN_RUN = ("window", "phase", "pinned", "metrics", "pinned_metrics")
_THIN_TOP = ("settings", "path")


def thin(snap: LiveSnapshot, previous: LiveSnapshot | None) -> LiveSnapshot:
    """`snap` with each field that is the very object of `previous`'s replaced by `_Same`."""
    if previous is None:
        return snap
    before = {run.name: run for run in previous.runs}
    runs = []
    for run in snap.runs:
        old = before.get(run.name)
        same: dict[str, Any] = {}
        if old is not None:
            same = {f: _Same for f in _THIN_RUN if getattr(run, f) is getattr(old, f)}
        runs.append(run._replace(**same))
    top = {f: _Same for f in _THIN_TOP if getattr(snap, f) is getattr(previous, f)}
    return dataclasses.replace(snap, runs=tuple(runs), **top)  # type: ignore[arg-type]


def thicken(thinned: LiveSnapshot, previous: LiveSnapshot | None, seq_base: int = 0) -> LiveSnapshot:
    """The snapshot `thin` was given, from the thinned one and the previous one; its seq shifted
    by `seq_base` (a run started over on another worker counts on)."""
    before = {run.name: run for run in previous.runs} if previous is not None else {}
    runs = []
    for run in thinned.runs:
        old = before.get(run.name)
        same = {f: getattr(old, f) for f in _THIN_RUN if getattr(run, f) is _Same} if old else {}
        runs.append(run._replace(**same))
    top: dict[str, Any] = {}
    for f in _THIN_TOP:
        if getattr(thinned, f) is _Same:
            top[f] = getattr(previous, f)
    return dataclasses.replace(thinned, runs=tuple(runs), seq=seq_base + thinned.seq, **top)


# -- the worker process ------------------------------------------------------------------------


def _serve(conn: Connection) -> None:
    """A worker process: its LiveRuns, by id, until the pipe closes."""
    runs: dict[int, LiveRun] = {}
    send_lock = threading.Lock()
    stop = threading.Event()
    published = Publications()  # (every run here announces to it: the sender wakes at each snapshot)
    last_sent = time.monotonic()

    def send(kind: str, key: int, payload: Any) -> None:
        nonlocal last_sent
        with send_lock:
            conn.send((kind, key, payload))
            last_sent = time.monotonic()

    def publish() -> None:
        sent: dict[int, LiveSnapshot] = {}
        try:
            while not stop.is_set():
                seen = published.count
                for rid, run in list(runs.items()):
                    events = run.events()
                    if events:
                        send("events", rid, events)
                    snap = run.snapshot()
                    if snap is not None and sent.get(rid) is not snap:
                        send("snapshot", rid, thin(snap, sent.get(rid)))
                        sent[rid] = snap
                for rid in set(sent) - set(runs):
                    del sent[rid]
                if time.monotonic() - last_sent >= BEAT:
                    send("beat", 0, None)  # (nothing else went: the server hears it is alive)
                published.wait_beyond(seen, IDLE)
        except (OSError, ValueError):  # the server closed the pipe (the main loop ends too)
            stop.set()

    def answer(rid: int, ticket: int, name: str, args: tuple) -> None:
        try:
            run = runs[rid]
            if name not in CALLS:
                raise ValueError(f"no call {name!r}")
            value = getattr(run, name)
            send("reply", ticket, (True, value(*args) if callable(value) else value))
        except Exception as exc:  # the caller gets the error, the worker goes on
            send("reply", ticket, (False, f"{type(exc).__name__}: {exc}"))

    send("beat", 0, None)  # its first word: started (the server gave it STARTUP, now HEARTBEAT)
    publisher = threading.Thread(target=publish, name="smc-worker-publish", daemon=True)
    publisher.start()  # (it beats while numba loads)
    from .. import laws

    laws.warm_up()  # before the first run, not in its first steps
    calls = ThreadPoolExecutor(max_workers=2, thread_name_prefix="smc-worker-call")
    try:
        while True:
            try:
                kind, rid, data = conn.recv()
            except (EOFError, OSError):
                break  # the server closed the pipe, or ended
            try:
                payload = pickle.loads(data)
                if kind == "open":
                    settings, model, options = payload
                    runs[rid] = LiveRun(settings, model, publications=published, **options).start()
                elif kind == "submit" and rid in runs:
                    runs[rid].submit(payload)
                elif kind == "call":
                    calls.submit(answer, rid, *payload)
                elif kind == "close" and rid in runs:
                    runs.pop(rid).stop()
            except Exception as exc:  # one run's bad message fails that run, not the others
                log.exception("worker: %s of run %d", kind, rid)
                if kind == "open":
                    send("failed", rid, f"{type(exc).__name__}: {exc}")
    finally:
        stop.set()
        published.announce()  # (the sender stops waiting)
        for run in runs.values():
            run.stop(1.0)
        calls.shutdown(wait=False, cancel_futures=True)


# -- the server's side -------------------------------------------------------------------------


class _Worker:
    """One worker process, the thread that reads what it sends and the one that writes to it."""

    def __init__(self) -> None:
        self._conn, child = _SPAWN.Pipe()
        self.process = _SPAWN.Process(target=_serve, args=(child,), name="smc-live-worker", daemon=True)
        self.process.start()
        child.close()
        self.runs: dict[int, RemoteRun] = {}
        self.alive = True
        self._closing = False
        self._started = time.monotonic()
        self._heard: float | None = None  # when it last sent anything [time.monotonic()]
        self._silent: str | None = None  # why it was declared lost (it stopped answering)
        self._outbox: deque[tuple[str, int, bytes]] = deque()
        self._wake = threading.Condition()  # guards alive and the outbox
        self._lock = threading.Lock()  # guards runs and the tickets
        self._tickets: dict[int, Future] = {}
        self._next_ticket = itertools.count(1)
        threading.Thread(target=self._read, name="smc-worker-read", daemon=True).start()
        self._writer = threading.Thread(target=self._write, name="smc-worker-write", daemon=True)
        self._writer.start()

    def send(self, kind: str, rid: int, payload: Any) -> bool:
        """Queue one message for the writing thread (this never waits on the worker); False if the
        worker is gone."""
        data = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
        with self._wake:
            if not self.alive:
                return False
            self._outbox.append((kind, rid, data))
            self._wake.notify()
        return True

    def _write(self) -> None:
        """Send the queued messages in order (a worker that stops reading blocks this thread alone,
        until it is declared lost)."""
        while True:
            with self._wake:
                self._wake.wait_for(lambda: self._outbox or not self.alive)
                if not self.alive:
                    return
                message = self._outbox.popleft()
            try:
                self._conn.send(message)
            except Exception:  # a broken pipe, or closed under the writing: the reader finds the end
                return

    def check(self, now: float) -> None:
        """Declare the worker lost if it has been silent past HEARTBEAT (STARTUP before its first
        word): kill it, and the reader tells its runs and fails its calls, as for a crash."""
        if not self.alive or self._silent is not None:
            return
        heard = self._heard
        silent = now - (self._started if heard is None else heard)
        if silent <= (STARTUP if heard is None else HEARTBEAT):
            return
        try:
            if self._conn.poll(0):
                return  # it spoke and this process has not read it yet (its reader was held up)
        except (OSError, ValueError):
            return  # (closed: it is ending anyway)
        self._silent = SILENT.format(seconds=silent)
        log.warning("worker process %s %s: declared lost", self.process.pid, self._silent)
        self.process.kill()  # (a stopped process dies too; its pipe ends, and the reader finds it)

    def call(self, rid: int, name: str, args: tuple) -> Any:
        """What the worker's run answers to `name(*args)`; WorkersLost if it cannot."""
        future: Future = Future()
        with self._lock:
            ticket = next(self._next_ticket)
            self._tickets[ticket] = future
        try:
            if not self.send("call", rid, (ticket, name, args)):
                raise WorkersLost(LOST.format(why=self._silent or "it no longer answers"))
            try:
                ok, value = future.result(CALL_TIMEOUT)
            except FutureTimeout:
                raise WorkersLost(
                    f"the simulation's worker process did not answer within {CALL_TIMEOUT:g} s"
                ) from None
        finally:
            with self._lock:
                self._tickets.pop(ticket, None)
        if not ok:
            raise WorkersLost(f"the simulation's worker process could not answer: {value}")
        return value

    def _read(self) -> None:
        while True:
            try:
                kind, key, payload = self._conn.recv()
            except (EOFError, OSError):
                break
            except Exception:  # a message that does not read (a bug): skip it, keep reading
                if self._closing:
                    break  # (closed under the reading)
                log.exception("from a worker process")
                continue
            self._heard = time.monotonic()
            if kind == "beat":
                continue
            with self._lock:
                run = self.runs.get(key)
                future = self._tickets.get(key) if kind == "reply" else None
            if future is not None:
                future.set_result(payload)
            elif run is not None:
                run._receive(kind, payload)
        with self._wake:
            self.alive = False
            self._outbox.clear()
            self._wake.notify_all()
        if self._closing:
            return
        self.process.join(2.0)
        code = self.process.exitcode
        why = self._silent or ("it was stopped" if code is None else f"exit code {code}")
        with self._lock:
            runs, tickets = list(self.runs.values()), list(self._tickets.values())
        for future in tickets:
            if not future.done():
                future.set_exception(WorkersLost(LOST.format(why=why)))
        for run in runs:
            run._lost(LOST.format(why=why))

    def close(self) -> None:
        with self._wake:
            self._closing = True
            self.alive = False
            self._outbox.clear()
            self._wake.notify_all()
        self._writer.join(1.0)
        if self._writer.is_alive():  # blocked writing to a worker that does not read
            self.process.kill()
            self._writer.join(1.0)
        self._conn.close()  # (the worker reads its end and stops its runs)
        self.process.join(3.0)
        if self.process.is_alive():
            self.process.kill()


class RunWorkers:
    """Worker processes for live runs (`processes`, default: one per core), started at once
    so that they are ready (numba loaded) when the first run comes."""

    def __init__(self, processes: int | None = None) -> None:
        if processes is not None and processes < 1:
            raise ValueError(f"processes must be at least 1, not {processes}")
        self.processes = processes or default_processes()
        self._lock = threading.Lock()
        self._ids = itertools.count(1)
        self._workers = [_Worker() for _ in range(self.processes)]
        self._closed = False
        self._closing = threading.Event()
        self._watcher = threading.Thread(target=self._watch, name="smc-worker-watch", daemon=True)
        self._watcher.start()

    def run(
        self, settings: LiveSettings | None = None, model: RobotModel | None = None, **options: Any
    ) -> RemoteRun:
        """A run in one of the worker processes, started by `start()`; `options` are LiveRun's
        keyword arguments (publish_hz, plot_points, plot_hz, metrics_window, metrics_hz, playing)."""
        return RemoteRun(self, settings or LiveSettings(), model or RobotModel(), options)

    @property
    def pids(self) -> list[int]:
        """The worker processes' ids (for a benchmark's CPU count)."""
        with self._lock:
            return [w.process.pid for w in self._workers if w.process.pid is not None]

    def _place(self, run: RemoteRun) -> tuple[_Worker, int]:
        """Attach `run` to the live worker with the fewest runs (a dead one is replaced first)."""
        with self._lock:
            if self._closed:
                raise WorkersLost("the run's worker processes were closed")
            self._workers = [w if w.alive else _Worker() for w in self._workers]
            worker = min(self._workers, key=lambda w: len(w.runs))
            rid = next(self._ids)
            with worker._lock:
                worker.runs[rid] = run
            return worker, rid

    def _watch(self) -> None:
        """Every BEAT, declare lost the workers silent past HEARTBEAT (`_Worker.check`)."""
        while not self._closing.wait(BEAT):
            with self._lock:
                workers = list(self._workers)
            for worker in workers:
                worker.check(time.monotonic())

    def close(self) -> None:
        """End every worker process (their runs with them)."""
        with self._lock:
            self._closed = True
            workers, self._workers = self._workers, []
        self._closing.set()
        for worker in workers:
            worker.close()
        self._watcher.join(BEAT + 1.0)


class RemoteRun:
    """A LiveRun in a worker process, through the same interface (`Run`). Thread-safe."""

    def __init__(self, pool: RunWorkers, settings: LiveSettings, model: RobotModel, options: dict) -> None:
        self._pool = pool
        self._settings, self._model, self._options = settings, model, dict(options)
        self._lock = threading.Lock()
        self._worker: _Worker | None = None
        self._rid = 0
        self._snapshot: LiveSnapshot | None = None
        self._publications = Publications()
        self._seq_base = 0
        self._events: deque[LiveEvent] = deque()
        self._stopped = False

    def start(self) -> RemoteRun:
        """Open the run in a worker process; returns self."""
        with self._lock:
            self._open()
        return self

    def _open(self) -> None:  # (self._lock held)
        if self._worker is not None:
            with self._worker._lock:
                self._worker.runs.pop(self._rid, None)
        self._worker, self._rid = self._pool._place(self)
        self._worker.send("open", self._rid, (self._settings, self._model, self._options))

    def stop(self, timeout: float = 5.0) -> None:
        """Close the run in its worker (it ends there; this does not wait)."""
        with self._lock:
            self._stopped = True
            worker, self._worker = self._worker, None
        if worker is not None:
            worker.send("close", self._rid, None)
            with worker._lock:
                worker.runs.pop(self._rid, None)

    @property
    def alive(self) -> bool:
        """Whether the run was started and not stopped (its worker may have ended: see `_lost`)."""
        return self._worker is not None and not self._stopped

    def submit(self, command: Command) -> None:
        """Queue a command for the run (never raises; a run whose worker ended starts over first)."""
        with self._lock:
            if self._stopped or self._worker is None:
                return
            if isinstance(command, ChangeRobot):
                self._model, self._settings = command.model, command.settings
            if not self._worker.alive:
                self._restart()
            self._worker.send("submit", self._rid, command)

    def _restart(self) -> None:  # (self._lock held)
        snap = self._snapshot
        if snap is not None:
            self._settings = snap.settings
            message = "starting the run over in a new worker process"
            snap = dataclasses.replace(
                snap, seq=snap.seq + 1, status="preparing", message=message, published=time.monotonic()
            )
            self._snapshot, self._seq_base = snap, snap.seq
            self._publications.announce()
        self._open()

    def snapshot(self) -> LiveSnapshot | None:
        """The latest snapshot its worker sent (None until the first)."""
        return self._snapshot

    def wait_published(self, after: int, timeout: float) -> None:
        """Return once a snapshot newer than seq `after` is here, or after `timeout` [s]."""
        self._publications.wait_after(self.snapshot, after, timeout)

    def events(self) -> list[LiveEvent]:
        """Events since the last call, oldest first."""
        return drained(self._events)

    def _call(self, name: str, *args: Any) -> Any:
        worker = self._worker
        if worker is None or not worker.alive:
            raise WorkersLost(LOST.format(why="it is gone"))
        return worker.call(self._rid, name, args)

    def export_logs(self) -> list[RunLog]:
        """A copy of each running controller's log (sent by the worker)."""
        return self._call("export_logs")

    def logs(self) -> dict[str, RunLog]:
        """A copy of each running controller's log, by controller name."""
        return {log.controller: log for log in self.export_logs()}

    def export_csv(self) -> dict[str, str]:
        """The current run of each controller as CSV text, by name (built in the worker)."""
        return self._call("export_csv")

    def detail_windows(self, t0: float, t1: float, points: int) -> dict[str, dict[str, np.ndarray]]:
        """A drag-zoom's detail of each controller between t0 and t1 [s] (built in the worker)."""
        return self._call("detail_windows", t0, t1, points)

    def configs(self) -> dict[str, SimConfig]:
        """The configuration each running controller's simulation uses now, by controller name."""
        return self._call("configs")

    @property
    def pushing(self) -> bool:
        """Whether a push acts on the arms now."""
        return bool(self._call("pushing"))

    # -- what the worker sends (its reading thread) ----------------------------------------------

    def _receive(self, kind: str, payload: Any) -> None:
        if kind == "snapshot":
            self._snapshot = thicken(payload, self._snapshot, self._seq_base)
            self._publications.announce()
        elif kind == "events":
            self._events.extend(payload)
        elif kind == "failed":
            self._lost(f"the run could not start in its worker process: {payload}")

    def _lost(self, message: str) -> None:
        """Its worker ended: the run says so (status "error") until a command starts it over."""
        prev = self._snapshot
        if prev is not None:
            snap = dataclasses.replace(
                prev,
                seq=prev.seq + 1,
                status="error",
                message=message,
                playing=False,
                rtf=0.0,
                published=time.monotonic(),
            )
        else:
            snap = LiveSnapshot(
                self._seq_base + 1, "error", message, self._settings, False, 0.0, 0.0,
                (), np.zeros((0, 3)), robot_key(self._model), self._model.joint_names,
                published=time.monotonic(),
            )  # fmt: skip
        self._snapshot = snap
        self._publications.announce()
        self._events.append(LiveEvent("error", message))
