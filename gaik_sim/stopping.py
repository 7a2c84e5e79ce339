"""Stopping a run by signal: SIGINT (Ctrl-C) and SIGTERM (what `timeout`, SLURM, Kubernetes, systemd and Ray's
job stop send) are handled alike.

A long run (optimize-cycle, a sweep, bound-cycle) steps inside `graceful_stop()`:

    with graceful_stop() as stop:
        while not stop.requested:   # the first signal lets the current step finish ...
            step()                  # ... a second raises Interrupted(signum) inside it, at once
    if stop.requested:
        save(); say what was kept; exit stop.exit_code       # 130 for SIGINT, 143 for SIGTERM

Blocks nest and share one request (a sweep's entries, an optimisation run by a sweep; threads see the request
of the main thread's block). Outside any block, `sigterm_interrupts()` (every command, cli.common.run) makes
SIGTERM raise Interrupted(SIGTERM) at once, as Python makes SIGINT raise KeyboardInterrupt: a command without
steps cleans up (temporary files, staging folders, locks) and exits 143.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

from .errors import Interrupted

__all__ = [
    "STOP_SIGNALS",
    "StopRequest",
    "exit_code",
    "graceful_stop",
    "signal_name",
    "sigterm_interrupts",
]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def exit_code(signum: int) -> int:
    """The shell's convention: 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signum)


class StopRequest:
    """Whether, and by which signal, a stop was requested. The first signal only records itself; a second
    (either kind) raises Interrupted where the process is."""

    def __init__(self) -> None:
        self.signum: int | None = None

    @property
    def requested(self) -> bool:
        return self.signum is not None

    @property
    def name(self) -> str:
        return signal_name(self.signum) if self.signum is not None else ""

    @property
    def exit_code(self) -> int:
        return exit_code(self.signum) if self.signum is not None else 0

    def _on_signal(self, signum, frame) -> None:
        if self.signum is not None:
            raise Interrupted(signum)
        self.signum = int(signum)


_active: StopRequest | None = None


def _install(handler) -> dict:
    return {s: signal.signal(s, handler) for s in STOP_SIGNALS}


def _restore(previous: dict) -> None:
    for s, handler in previous.items():
        signal.signal(s, handler if handler is not None else signal.SIG_DFL)


@contextlib.contextmanager
def graceful_stop() -> Iterator[StopRequest]:
    """The stop request of this run: first SIGINT/SIGTERM recorded, a second raises Interrupted.

    Nested blocks, and blocks in other threads while one is active, share the active request. A block entered
    in another thread with none active gets a request no signal sets (signals reach the main thread only)."""
    global _active
    if _active is not None:
        yield _active
        return
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = _install(stop._on_signal)
    _active = stop
    try:
        yield stop
    finally:
        _active = None
        _restore(previous)


def _sigterm(signum, frame):
    raise Interrupted(signum)


@contextlib.contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises Interrupted(SIGTERM) at once (as SIGINT raises KeyboardInterrupt), in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)
