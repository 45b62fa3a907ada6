"""Exit codes of the ``wavecouple`` command, and how an interrupted run is recognised.

- 0: done; 2: bad input (nothing run); 3: the run stopped (instability, a guard, the
  coupling); 130: interrupted (Ctrl-C, 128 + SIGINT, as a shell reports it).
In every case but 2 the outputs written so far stay readable.
"""
from __future__ import annotations

EXIT_BAD_INPUT = 2
EXIT_STOPPED = 3
EXIT_INTERRUPTED = 130


def interrupted(exc: BaseException | None) -> bool:
    """True for Ctrl-C, also when it arrived inside a compiled kernel: numba then raises
    ``SystemError`` (a result with an exception set) caused by the ``KeyboardInterrupt``."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


# Run-time stops that are the physics or the coupling refusing to go on (a blow-up, a guard,
# a failed peer), not a defect: a message and EXIT_STOPPED, no traceback. Matched by class
# name so that the CLI needs no numba import to recognise them.
STOP_ERRORS = frozenset({"InstabilityError", "GuardError", "CouplingError"})


def stopped(exc: BaseException) -> bool:
    """True when ``exc`` is (a subclass of) one of :data:`STOP_ERRORS`."""
    return any(cls.__name__ in STOP_ERRORS for cls in type(exc).__mro__)
