"""How busy the machine's cores are with other processes (Linux /proc/stat).

numba's parallel loops run on OpenMP (GNU libgomp) here: a thread that finishes its
share of a loop spins for the others before it sleeps. With every core free that is the
fastest choice; when another process holds a core, the spinning threads and the one
descheduled thread wait for each other at every loop. Measured on 2 cores
(dam break, dp 0.02, 0.6 s, session 19): 7.3 s alone on 2 threads, 11.4 s on 1 thread;
two such runs at once took 33 s each on 2 threads, 10 s each on 1 thread or with
OMP_WAIT_POLICY=PASSIVE (which alone took 15.5-17 s). Hence an advice line, not a
changed default.
"""
from __future__ import annotations

import os
import time


def _cpu_times() -> tuple[int, int] | None:
    """(busy, total) jiffies of all cores since boot, or None where /proc/stat is absent."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu":
        return None
    values = [int(v) for v in fields[1:9]]   # user nice system idle iowait irq softirq steal
    # (guest and guest_nice, fields 9-10, are already counted in user and nice)
    idle = values[3] + (values[4] if len(values) > 4 else 0)   # idle + iowait
    return sum(values) - idle, sum(values)


def busy_cores(sample_s: float = 0.25) -> float | None:
    """Cores kept busy by other processes over ``sample_s`` (this process sleeps meanwhile)."""
    a = _cpu_times()
    if a is None:
        return None
    time.sleep(sample_s)
    b = _cpu_times()
    if b is None or b[1] <= a[1]:
        return None
    return (b[0] - a[0]) / (b[1] - a[1]) * (os.cpu_count() or 1)


def oversubscription_advice(threads_setting: int, busy: float | None, cores: int | None = None) -> str | None:
    """An advice line when a run that takes every core (``run.threads = 0``) starts while
    other processes keep at least half a core busy."""
    cores = cores or os.cpu_count() or 1
    if threads_setting != 0 or cores < 2 or busy is None or busy < 0.5:
        return None
    free = max(1, cores - round(busy))
    return (f"{busy:.1f} of {cores} cores are busy with other processes: numba's threads spin-wait for each "
            f"other, and runs on a shared machine measured 3x slower (two 2-thread runs on 2 cores: 33 s each, "
            f"against 10 s each on one thread); --set run.threads={free} (or OMP_WAIT_POLICY=PASSIVE) runs "
            "better beside them")
