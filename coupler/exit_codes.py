"""Exit codes of the ``wavecouple`` command, and how an interrupted run is recognised.

- 0: done; 2: bad input (nothing run); 3: the run stopped (instability, a guard, the
  coupling); 130: interrupted (Ctrl-C, 128 + SIGINT, as a shell reports it); 143: terminated
  (SIGTERM, 128 + 15: what a batch scheduler sends at the time limit, and ``kill``).
In every case but 2 the outputs written so far stay readable, and every file of the run ends
on the same output time: a signal that arrives while the writers of one output time run takes
effect after the last of them (:func:`deferred_interrupts`).
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

EXIT_BAD_INPUT = 2
EXIT_STOPPED = 3
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
#: the exit codes of an interrupted run (Ctrl-C, SIGTERM)
INTERRUPT_CODES = (EXIT_INTERRUPTED, EXIT_TERMINATED)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the run is (as Ctrl-C raises KeyboardInterrupt), so that the run
    stops the same way: outputs closed and readable, a message, exit 143."""


#: the signals this process's handlers have raised, first first. An exception raised by a
#: signal handler can land inside a C callback, which swallows it (llvmlite's object-cache hook
#: during numba's compilation: "Exception ignored on calling ctypes callback function") or
#: turns it into another error (h5py writing an attribute: TypeError); the record keeps the
#: signal, so the run still stops with its exit code (:func:`raise_if_signalled`,
#: :func:`interruption`). Found by a SIGTERM 2 s into a run: exit 0, or 1 with a traceback.
_received: list[int] = []


def _raise_terminated(signum, frame):
    _received.append(signum)
    raise Terminated(f"signal {signum}")


def _raise_interrupt(signum, frame):
    _received.append(signum)
    signal.default_int_handler(signum, frame)


def handle_sigterm() -> None:
    """Turn SIGTERM into :class:`Terminated` in this process (main thread only)."""
    signal.signal(signal.SIGTERM, _raise_terminated)


def handle_signals() -> None:
    """The CLI's handlers: SIGTERM raises :class:`Terminated`, SIGINT KeyboardInterrupt, and
    both are recorded (:data:`_received`)."""
    handle_sigterm()
    signal.signal(signal.SIGINT, _raise_interrupt)


def forget_signals() -> None:
    """Clear the record: each ``wavecouple`` command starts with none (an earlier command in
    the same process, a test, may have been stopped by one)."""
    _received.clear()


def signal_received() -> int | None:
    """The first signal this process's handlers raised, or None."""
    return _received[0] if _received else None


def raise_if_signalled() -> None:
    """Raise again a signal whose exception a C callback swallowed: the CLI calls it once the
    build is done, before the time loop."""
    sig = signal_received()
    if sig == signal.SIGTERM:
        raise Terminated(f"signal {sig}")
    if sig is not None:
        raise KeyboardInterrupt


_DEFERRED = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def deferred_interrupts():
    """Hold SIGINT and SIGTERM while the block runs; one that arrived is raised again at its end,
    so it takes effect (KeyboardInterrupt, :class:`Terminated`, or the default action) as
    if it had arrived then. The time loop wraps the writes of one output time in it: a signal
    landing between two writers once left farfield.nc one record longer than gauges.nc.
    Outside the main thread (which alone runs Python signal handlers) it holds nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def hold(signum, frame):
        caught.append(signum)

    saved = []
    try:
        for sig in _DEFERRED:
            old = signal.getsignal(sig)
            if old is not None:   # None: a handler not set from Python, which could not be put back
                signal.signal(sig, hold)
                saved.append((sig, old))
        yield
    finally:
        for sig, old in saved:
            signal.signal(sig, old)
        if caught:
            signal.raise_signal(caught[0])


def _in_chain(exc: BaseException | None, cls: type) -> bool:
    """Whether ``exc`` or an exception it was raised from (cause or context) is a ``cls``."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, cls):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def interrupted(exc: BaseException | None) -> bool:
    """True for Ctrl-C (and SIGTERM), also when it arrived inside a compiled kernel: numba then
    raises ``SystemError`` (a result with an exception set) caused by the ``KeyboardInterrupt``."""
    return _in_chain(exc, KeyboardInterrupt)


def interruption(exc: BaseException | None) -> tuple[int, str] | None:
    """(exit code, what happened) of an interrupted run, or None when ``exc`` is no interrupt.
    Any exception counts as the interrupt once a signal was received: a C callback can turn
    the handler's exception into another (:data:`_received`)."""
    if not interrupted(exc):
        sig = signal_received()
        if sig is None or exc is None:
            return None
        return (EXIT_TERMINATED, "terminated (SIGTERM)") if sig == signal.SIGTERM else (EXIT_INTERRUPTED, "interrupted")
    if _in_chain(exc, Terminated):
        return EXIT_TERMINATED, "terminated (SIGTERM)"
    return EXIT_INTERRUPTED, "interrupted"


# Run-time stops that are the physics or the coupling refusing to go on (a blow-up, a guard,
# a failed peer), not a defect: a message and EXIT_STOPPED, no traceback. Matched by class
# name so that the CLI needs no numba import to recognise them.
STOP_ERRORS = frozenset({"InstabilityError", "GuardError", "CouplingError", "DiskFullError"})


def peer_interrupted(exc: BaseException | None) -> bool:
    """True for the error an MPI rank raises when its peer reported an interrupt (Ctrl-C or
    SIGTERM sent to that rank alone): a ``CouplingError`` from the peer carrying the
    interrupt's exit code."""
    return (type(exc).__name__ == "CouplingError" and getattr(exc, "from_peer", False)
            and getattr(exc, "code", None) in INTERRUPT_CODES)


def stopped(exc: BaseException) -> bool:
    """True when ``exc`` is (a subclass of) one of :data:`STOP_ERRORS`."""
    return any(cls.__name__ in STOP_ERRORS for cls in type(exc).__mro__)
