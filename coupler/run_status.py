"""The run's status in ``run_info.json``: written when a run starts, marked when it ends.

A run used to write ``run_info.json`` only when it completed. An interrupted or stopped run
then left no record of itself, or left the previous run's file in the folder, and
``wavecouple report`` took the new outputs for another scene's (it matches each file's
``scene_sha256`` against this file). Now the file names the running scene from the start,
and its ``status`` is ``running``, ``completed``, ``interrupted`` (Ctrl-C, SIGTERM) or
``stopped`` (a guard or a failed coupling), with the model time it ended at.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

FILE = "run_info.json"


def read(out: Path) -> dict:
    """The folder's record ({} when it has none or it cannot be read)."""
    try:
        info = json.loads((Path(out) / FILE).read_text())
    except (OSError, ValueError):
        return {}
    return info if isinstance(info, dict) else {}


def _write(out: Path, info: dict) -> None:
    path = Path(out) / FILE
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(info, indent=2, default=float))
    tmp.replace(path)   # never a half-written file for report to read


def begin(out: Path, scene_hash: str, restarted: bool = False) -> None:
    """A fresh run replaces any earlier run's record; a restart keeps what its first part
    recorded and is running again."""
    info = read(out) if restarted else {}
    info.update(status="running", scene_sha256=scene_hash,
                started=time.strftime("%Y-%m-%dT%H:%M:%S%z"), restarted=restarted)
    for key in ("stopped_at_s", "stop_reason"):
        info.pop(key, None)
    _write(out, info)


def record(out: Path, summary: dict) -> None:
    """The run's summary (steps, wall time, rates, ...) added to the record ``begin`` wrote, so
    that ``started`` and ``restarted`` stay (after a restart the counts are this part's)."""
    info = read(out)
    info.update(summary)
    _write(out, info)


def end(out: Path, status: str, time_s: float | None = None, reason: str | None = None) -> None:
    """Mark how the run ended, keeping what the run wrote (its summary when it completed).
    Called while a run is stopping: a file that cannot be written (a full disk) is said on
    stderr and never masks the error that stopped the run."""
    info = read(out)
    info["status"] = status
    if status != "completed":
        from coupler.schedules import decimal_time

        # as the files stamp it (25.3, not the model clock's 25.29999999999963)
        info["stopped_at_s"] = None if time_s is None else decimal_time(time_s)
        info["stop_reason"] = reason
    try:
        _write(out, info)
    except OSError as exc:
        import sys

        print(f"wavecouple: could not mark {FILE} {status!r}: {exc}", file=sys.stderr)


def status_line(out: Path) -> str | None:
    """What ``report`` says about a run that did not complete (None when it did, or when
    the folder holds no status: a run of an older version)."""
    info = read(out)
    status = info.get("status")
    if status in (None, "completed"):
        return None
    if status == "running":
        return "the run is still going, or it died without marking its end (run_info.json says 'running')"
    at = info.get("stopped_at_s")
    # the model's last completed time; an instability names the time of the step or stage
    # that failed (one step later) in its own reason
    where = f" after its step to t = {at:.4g} s" if isinstance(at, (int, float)) else ""
    reason = info.get("stop_reason")
    why = f" ({reason})" if reason and reason != status else ""
    return f"the run was {status}{why}{where}"
