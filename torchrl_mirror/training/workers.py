r"""Asynchronous worker processes that are watched: a worker that raises or is killed is
noticed within a fraction of a second and reported by rank and reason, and every worker
can be paused (for evaluation or a checkpoint) and stopped. Nothing waits forever.

Workers run ``target(rank, control, *args)`` in ``torch.multiprocessing`` processes
(start method spawn, as TorchRL sets it). They ignore SIGINT — the parent decides what
Ctrl-C means — and call ``control.checkpoint()`` between updates, which returns False
once they should stop and blocks while the pool is paused.

Example (run as a script; spawned workers need an importable target)::

    pool = WorkerPool(train_worker, n_workers=2, args=(shared_model,))
    pool.start()
    while not pool.all_finished():
        pool.raise_if_failed(timeout=0.1)
    pool.stop()
"""

from __future__ import annotations

import contextlib
import queue
import signal
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import wait

import torch.multiprocessing as mp

__all__ = ["WorkerPool", "WorkerControl", "WorkerError"]


class WorkerError(RuntimeError):
    """A worker raised or died. ``rank`` is the worker, ``reason`` one line."""

    def __init__(self, rank: int, reason: str) -> None:
        super().__init__(f"worker {rank} failed: {reason}")
        self.rank, self.reason = rank, reason


class WorkerControl:
    """The worker's side: stop and pause flags, and where to report errors."""

    def __init__(self, ctx, n_workers: int) -> None:
        self._stop = ctx.Event()
        self._running = ctx.Event()
        self._running.set()
        self._waiting = ctx.Array("b", n_workers)
        self._errors = ctx.Queue()
        self.rank = -1

    def checkpoint(self) -> bool:
        """Between updates: block while paused; False once the worker should stop."""
        while not self._running.is_set() and not self._stop.is_set():
            self._waiting[self.rank] = 1  # re-asserted: the parent clears it on resume
            self._running.wait(0.05)
        self._waiting[self.rank] = 0
        return not self._stop.is_set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()


def _worker_main(rank: int, control: WorkerControl, target: Callable, args: tuple) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    control.rank = rank
    try:
        target(rank, control, *args)
    except BaseException as err:  # report any failure with its origin, then exit non-zero
        frame = traceback.extract_tb(err.__traceback__)[-1] if err.__traceback__ else None
        where = f" ({frame.filename.split('/')[-1]}:{frame.lineno})" if frame else ""
        control._errors.put((rank, f"{type(err).__name__}: {err}{where}"))
        raise SystemExit(1) from None
    finally:
        control._waiting[rank] = 1  # a finished worker never holds up a pause


class WorkerPool:
    """``n_workers`` watched processes running ``target(rank, control, *args)``."""

    def __init__(self, target: Callable, n_workers: int, args: tuple = ()) -> None:
        if n_workers < 1:
            raise ValueError(f"workers: must be ≥ 1, got {n_workers}")
        self._ctx = mp.get_context("spawn")
        self.control = WorkerControl(self._ctx, n_workers)
        self.processes = [
            self._ctx.Process(target=_worker_main, args=(r, self.control, target, args),
                              name=f"worker-{r}", daemon=True)
            for r in range(n_workers)
        ]

    def start(self, paused: bool = False) -> None:
        """Start the workers; ``paused=True`` holds them at their first
        ``control.checkpoint()`` until :meth:`resume` (e.g. until all are built)."""
        if paused:
            self.control._running.clear()
        for process in self.processes:
            process.start()

    def wait_until_paused(self, timeout: float = 120.0) -> None:
        """Block until every live worker waits at ``control.checkpoint()``."""
        deadline = time.monotonic() + timeout
        while not all(self.control._waiting[r] == 1 or not p.is_alive()
                      for r, p in enumerate(self.processes)):
            self.raise_if_failed(0.01)
            if time.monotonic() > deadline:
                raise TimeoutError(f"workers did not pause within {timeout} s")

    def resume(self) -> None:
        """Let every paused worker go on (after :meth:`paused` or ``start(paused=True)``)."""
        for rank in range(len(self.processes)):
            self.control._waiting[rank] = 0
        self.control._running.set()

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self.processes]

    def all_finished(self) -> bool:
        return all(not p.is_alive() for p in self.processes)

    def raise_if_failed(self, timeout: float = 0.0) -> None:
        """Wait up to ``timeout`` s for a worker to end; raise WorkerError if one raised
        or died (killed by a signal, or a non-zero exit)."""
        alive = [p.sentinel for p in self.processes if p.is_alive()]
        if alive and timeout > 0:
            wait(alive, timeout)
        error = self._next_error(None)
        if error is not None:
            raise WorkerError(*error)
        for rank, process in enumerate(self.processes):
            code = process.exitcode
            if code is None or code == 0:
                continue
            error = self._next_error(1.0)  # its message may still be in flight
            if error is not None:
                raise WorkerError(*error)
            reason = (f"killed by signal {-code} ({signal.Signals(-code).name})" if code < 0
                      else f"exited with status {code}")
            raise WorkerError(rank, reason)

    def _next_error(self, timeout: float | None) -> tuple[int, str] | None:
        try:
            if timeout is None:
                return self.control._errors.get_nowait()
            return self.control._errors.get(timeout=timeout)
        except queue.Empty:
            return None

    @contextlib.contextmanager
    def paused(self, timeout: float = 30.0):
        """Hold every worker between updates for the duration of the block."""
        self.control._running.clear()
        try:
            self.wait_until_paused(timeout)
            yield
        finally:
            self.resume()

    def stop(self, timeout: float = 10.0) -> None:
        """Ask every worker to stop, wait up to ``timeout`` s, then terminate and kill."""
        self.control._stop.set()
        self.control._running.set()
        deadline = time.monotonic() + timeout
        for process in self.processes:
            process.join(max(0.0, deadline - time.monotonic()))
        for process in self.processes:
            if process.is_alive():
                process.terminate()
                process.join(2.0)
            if process.is_alive():
                process.kill()
                process.join(2.0)
