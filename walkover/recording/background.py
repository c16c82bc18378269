"""A run's observers served from a second thread, so the recording writes while the physics steps.

The C step loop releases the GIL (ctypes does for every call into it), so on a machine with a core
to spare the MCAP and rerun writers cost no wall time beside it.
"""
from __future__ import annotations

import queue
import sys
import threading

BATCH = 256  # samples handed over at a time at least: one queue operation per batch, not per block
# s: how long the worker may keep the GIL when the runner's thread, back from C, asks for it. With Python's
# default 5 ms every return from the C loop, and every MuJoCo call from Python, could wait that long.
# Process-wide, so it is set only while a Background is open.
SWITCH_INTERVAL = 1e-4


class Background:
    """Forwards the runner's observer calls (samples, impact, disturbance, event) to `observers` from one worker
    thread, in the order they were made. `close()` returns once every call has been made, and raises the first
    error an observer raised (after that error no observer is called again)."""

    def __init__(self, observers):
        self._observers = list(observers)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._pending: list = []
        self._rows = 0  # samples in _pending
        self._error: BaseException | None = None
        self._interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL)
        self._thread = threading.Thread(target=self._work, name="walkover-observers", daemon=True)
        self._thread.start()

    # --- the runner's observer interface ---
    def samples(self, block) -> None:
        self._pending.append(("samples", (block,)))
        self._rows += len(block)
        if self._rows >= BATCH:
            self._hand_over()

    def impact(self, imp) -> None:
        self._call("impact", imp)

    def disturbance(self, push, active: bool, t: float) -> None:
        self._call("disturbance", push, active, t)

    def event(self, t: float, text: str, level: str = "info") -> None:
        self._call("event", t, text, level)

    # --- plumbing ---
    def _call(self, name: str, *args) -> None:
        self._pending.append((name, args))
        self._hand_over()

    def _hand_over(self) -> None:
        if self._error is not None:
            raise self._error
        self._queue.put(self._pending)
        self._pending, self._rows = [], 0

    def _work(self) -> None:
        while (batch := self._queue.get()) is not None:
            if self._error is not None:
                continue  # drain without calling: the error is raised in the runner's thread
            try:
                for name, args in batch:
                    if name == "samples":
                        args[0].deliver(self._observers)
                        continue
                    for obs in self._observers:
                        method = getattr(obs, name, None)
                        if method is not None:
                            method(*args)
            except BaseException as e:  # noqa: BLE001 - re-raised in the caller's thread
                self._error = e

    def close(self) -> None:
        """Make every call still pending, wait for the worker, and raise an observer's error if there was one."""
        try:
            if self._thread.is_alive():
                self._queue.put(self._pending)
                self._pending, self._rows = [], 0
                self._queue.put(None)
                while self._thread.is_alive():
                    self._thread.join(0.1)  # a join with a timeout, so Ctrl-C is still seen
        finally:
            sys.setswitchinterval(self._interval)
        if self._error is not None:
            raise self._error


__all__ = ["Background"]
