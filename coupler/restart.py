"""Checkpoints on a schedule, and ``--restart DIR``.

Every ``run.checkpoint_interval`` (from the first interval on: a checkpoint at t = 0
would only restart the run) each process writes ``checkpoint_<role>_<time>.h5`` with
the complete state of its model, its schedules and the record counts of its output
files, with the version, the scene and its hash as attributes. Each role keeps its
checkpoints from the newest time every role of the run has, plus the common time
before that: an MPI far field runs up to ``coupling.window`` frames ahead of the SPH,
and keeping its own two newest once deleted every time the SPH had reached. Those older
than another role's oldest go too (an MPI far field's while the SPH waited for the
wave), and each rank prunes every role's (:func:`prune_checkpoints`). A
checkpoint that cannot be written (a full disk) is reported and skipped; the run goes
on and the older checkpoints stay.
A restart rebuilds the run from the same scene with its output files reopened,
loads the newest checkpoint that every role has and that opens (so the far-field and
SPH ranks of an MPI job agree on the time; a truncated newest one falls back to the
one before), drops output records written after it, and carries on: the continued
run is the uninterrupted one, bit for bit (with the same compiled numba kernels:
docs/mpi_reproducibility.md). A different scene, --set override or version is refused, naming what
differs. Output records are
stamped from the model's time alone (:meth:`coupler.schedules.TimeInterval.stamp`), so the
continued records carry the same times as the uninterrupted run's.
"""
from __future__ import annotations

import json
import math
import re
import sys
from contextlib import contextmanager
from pathlib import Path

from coupler.exit_codes import deferred_interrupts
from coupler.output.checkpoint import read_checkpoint, write_checkpoint
from coupler.output.h5part import H5PartWriter
from coupler.output.netcdf import TimeSeriesFile, flush_all
from coupler.schema import SceneError

#: bumped when the state or an output layout changes within a version: 2 since session 19
#: (kinematics.nc's u, w on (time, z, x); checkpoints that carry the version and the scene)
CHECKPOINT_FORMAT = 2

_NAME = re.compile(r"checkpoint_(?P<role>\w+?)_(?P<time>[0-9.]+)\.h5$")


@contextmanager
def output_files(resume: bool = False):
    """Collect the output files created inside the block (reopening them when resuming)."""
    files: list = []
    TimeSeriesFile.registry = H5PartWriter.registry = files
    TimeSeriesFile.resume = H5PartWriter.resume = resume
    try:
        yield files
    finally:
        TimeSeriesFile.registry = H5PartWriter.registry = None
        TimeSeriesFile.resume = H5PartWriter.resume = False


def _state(sim, files, extra: dict) -> dict:
    return {"model": sim.model, "schedules": [s for s, _ in sim._scheduled()], "files": files, **extra}


class Checkpointer:
    """A callback writing the state of one role's run (keeps the two newest)."""

    def __init__(self, directory: Path, role: str, sim, files: list, scene, extra: dict | None = None,
                 roles: tuple[str, ...] | None = None):
        self.directory = Path(directory)
        self.role = role
        self.roles = roles or (role,)
        self.sim = sim
        self.files = files
        self.scene = scene
        self.extra = extra or {}
        self.written: list[Path] = []

    def __call__(self, model) -> None:
        if model.time == 0.0 and model.iteration == 0:
            return   # the start: restarting from it is running again
        from coupler.scene import VERSION

        with deferred_interrupts():   # a signal now would leave a flush half done
            flush_all()  # the checkpoint's record counts must match the files
            path = self.directory / f"checkpoint_{self.role}_{model.time:.9f}.h5"
            try:
                from coupler.output.space import DiskFullError, ensure_space

                # the last one's size is the next one's, near enough
                need = max((p.stat().st_size for p in self.written if p.exists()), default=0)
                ensure_space(self.directory, need, path.name)
                write_checkpoint(path, _state(self.sim, self.files, self.extra),
                                 {"time": model.time, "iteration": model.iteration, "scene_sha256": self.scene.hash,
                                  "role": self.role, "wavecouple_version": VERSION,
                                  "checkpoint_format": CHECKPOINT_FORMAT,
                                  "scene": json.dumps(self.scene.to_dict(), sort_keys=True)})
            except (OSError, RuntimeError, DiskFullError) as exc:   # h5py reports a full disk as either
                path.with_suffix(".tmp").unlink(missing_ok=True)
                if type(exc) is RuntimeError and "errno" not in str(exc).lower():
                    raise   # not a write failure (h5py's carry an errno): a defect to see
                older = sorted(checkpoints(self.directory).get(self.role, {}), key=float)
                kept = f"the one at t = {float(older[-1]):g} s is intact" if older else "there is no older one"
                print(f"wavecouple: could not write checkpoint {path.name} ({exc}); the run goes on without it "
                      f"and {kept}", file=sys.stderr)
                return
            self.written.append(path)
            prune_checkpoints(self.directory, self.role, keep=2, roles=self.roles)


def prune_checkpoints(directory: Path, role: str, keep: int = 2, roles: tuple[str, ...] | None = None) -> None:
    """Delete the checkpoints of every role in ``roles`` (default: ``role`` alone) that no
    restart can use: those older than the ``keep`` newest times that every role has (those
    and any later ones stay: the other roles may still reach them), and those older than
    another role's oldest, a time that role has passed without one and never comes back to
    (a restart starts each role at one of its own): the checkpoints an MPI far field wrote
    on its grid while the SPH waited for the wave. Each rank prunes the other roles' too:
    the far field runs ahead, so at its last checkpoint the SPH may have reached no common
    time yet, and its checkpoints of the wait stayed (16 files of a 4 s run). A checkpoint
    being written is never among them: each role writes its times in increasing order, so a
    new one is later than every time it has. Newest by the time in the name (sorting the
    names would put t = 100 s before t = 5 s)."""
    found = checkpoints(directory)
    roles = roles or (role,)
    if keep <= 0:
        for p in found.get(role, {}).values():
            p.unlink(missing_ok=True)
        return
    common = sorted(set.intersection(*(set(found.get(r, {})) for r in roles)), key=float)
    oldest_kept = float(common[-keep]) if len(common) >= keep else -math.inf
    oldest = {r: min(map(float, found[r])) for r in roles if found.get(r)}
    for r in roles:
        passed = max((t for o, t in oldest.items() if o != r), default=-math.inf)
        for t, p in found.get(r, {}).items():
            if float(t) < max(oldest_kept, passed):
                p.unlink(missing_ok=True)


def clear_for_fresh_run(directory: Path) -> str | None:
    """Before a fresh run (no ``--restart``) into ``directory``: what to do with the
    checkpoints an earlier run left there. The fresh run overwrites the outputs they belong
    to, and :func:`prune_checkpoints` would rank its own checkpoints against theirs: an
    earlier, longer run's newest times are every role's, so the new run's were deleted as it
    wrote them, and a later ``--restart`` resumed the earlier run's state over this run's
    files. Checkpoints that could continue a run that did not complete (``run_info.json``:
    interrupted, stopped, running or no record) are refused, naming the folder, before any
    work: starting afresh over them would lose that. Any others (a completed run's, which a
    restart cannot run longer, or an MPI job's stopped before its ranks shared a checkpoint
    time: the far field's of the SPH's wait) can continue nothing and are deleted; the line
    saying so is returned. None when the folder holds no checkpoint."""
    from coupler import run_status

    files = sorted(Path(directory).glob("checkpoint_*.h5"))
    if not files:
        return None
    info = run_status.read(directory)
    status = info.get("status")
    found = checkpoints(directory)
    # a --restart takes one of a run's role sets and ignores other roles' files beside it
    # (a folder an MPI job and then a one-process run wrote before this check)
    restartable = any(all(r in found for r in roles) and set.intersection(*(set(found[r]) for r in roles))
                      for roles in _HOW)
    if status != "completed" and restartable:
        at = info.get("stopped_at_s")
        record = Path(directory) / run_status.FILE
        when = (f" ({status}" + (f" at t = {at:g} s" if isinstance(at, (int, float)) else "") + ")" if status
                else " (the folder has no run_info.json)" if not record.exists()
                else " (its run_info.json does not read)" if not info
                else " (its run_info.json gives no status)")
        raise SceneError("--out", str(directory),
                         f"a folder without an unfinished run's checkpoints: it holds {len(files)} of a run that "
                         f"did not complete{when}. Continue that run with --restart {directory}, or start afresh "
                         f"in another folder (--out), or delete {Path(directory) / 'checkpoint_*.h5'} first")
    for p in files:
        p.unlink(missing_ok=True)
    whose = ("the completed earlier run" if status == "completed" else
             "an earlier run that no restart can continue (its roles share no checkpoint time)")
    return f"deleted the {len(files)} checkpoints of {whose} in {directory}, whose outputs this run overwrites"


def checkpoints(directory: Path) -> dict[str, dict[str, Path]]:
    """{role: {time string: path}} of the checkpoints in a run folder."""
    found: dict[str, dict[str, Path]] = {}
    for p in Path(directory).glob("checkpoint_*.h5"):
        m = _NAME.match(p.name)
        if m:
            found.setdefault(m["role"], {})[m["time"]] = p
    return found


_HOW = {("farfield", "sph"): "an MPI job's: restart it under `mpiexec -n 2` with coupling.transport = 'mpi'",
        ("inprocess",): "a one-process run's: restart it without mpiexec (coupling.transport not 'mpi')"}


def common_checkpoint_time(directory: Path, roles: tuple[str, ...], report: bool = True) -> str:
    """The newest time at which every role has a checkpoint that opens; an unreadable
    newer one (a truncated file) is passed over, and named when ``report`` (one MPI rank)."""
    found = checkpoints(directory)
    missing = [r for r in roles if r not in found]
    if missing:
        held = tuple(sorted(found))
        if held:
            what = _HOW.get(held, f"of {list(held)}")
            raise SceneError("--restart", str(directory), f"checkpoints of {list(roles)} for this run; the folder's "
                                                          f"checkpoints are {what}")
        raise SceneError("--restart", str(directory), "a run folder with checkpoints; it has none: the run ran "
                                                      "without run.checkpoint_interval or stopped before its first "
                                                      "one (a coupled SPH that waits for the wave writes its first "
                                                      "when it starts); run it again")
    common = sorted(set.intersection(*(set(found[r]) for r in roles)), key=float, reverse=True)
    if not common:
        raise SceneError("--restart", str(directory), f"checkpoints of {list(roles)} at a common time (the "
                         f"folder holds {', '.join(f'{r}: {sorted(found[r], key=float)}' for r in roles)})")
    for t in common:
        bad = [found[r][t].name for r in roles if not _readable(found[r][t])]
        if not bad:
            return t
        if report:
            print(f"wavecouple: checkpoint {', '.join(bad)} cannot be read (truncated or corrupt); trying the "
                  "one before", file=sys.stderr)
    raise SceneError("--restart", str(directory), "a folder with a readable checkpoint; every one is truncated or "
                                                  "corrupt")


def _readable(path: Path) -> bool:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return "time" in f.attrs and "model" in f
    except OSError:
        return False


def scene_differences(old: dict, new: dict) -> list[str]:
    """'section.key: old -> new' for every key the two resolved scenes set differently."""
    out = []
    for sec in sorted(set(old) | set(new)):
        a, b = old.get(sec), new.get(sec)
        if a is None or b is None:
            out.append(f"[{sec}]: {'absent' if a is None else 'present'} -> {'absent' if b is None else 'present'}")
            continue
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                out.append(f"{sec}.{key}: {a.get(key)!r} -> {b.get(key)!r}")
    return out


def restore(directory: Path, role: str, time_key: str, sim, files: list, scene, extra: dict | None = None) -> float:
    """Load ``role``'s checkpoint at ``time_key`` into a freshly built run; returns its time."""
    path = checkpoints(directory)[role][time_key]
    check_checkpoint(path, scene, directory)
    attrs = read_checkpoint(path, _state(sim, files, extra or {}))
    for f in files:
        f.truncate()
    return float(attrs["time"])


def check_checkpoint(path: Path, scene, directory: Path) -> None:
    """Refuse a checkpoint written by another scene (naming the keys that differ) or by
    another version; reads the attributes only, so the CLI calls it before building."""
    import h5py

    from coupler.scene import VERSION

    with h5py.File(path, "r") as f:
        head = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    if head.get("scene_sha256") != scene.hash:
        diff = scene_differences(json.loads(head["scene"]), scene.to_dict()) if "scene" in head else []
        what = f": {'; '.join(diff)}" if diff else ""
        raise SceneError("--restart", str(directory),
                         f"the scene (and --set overrides) that wrote the checkpoint; this one differs{what}. A "
                         "restart continues that scene (it cannot run longer: start a new run for that)")
    fmt = int(head.get("checkpoint_format", 1))
    if fmt != CHECKPOINT_FORMAT:
        raise SceneError("--restart", str(directory), f"checkpoints of format {CHECKPOINT_FORMAT}: these have format "
                                                      f"{fmt}, written by another wavecouple (restart with that one)")
    if head.get("wavecouple_version", VERSION) != VERSION:
        raise SceneError("--restart", str(directory), f"checkpoints of this version: they were written by wavecouple "
                                                      f"{head['wavecouple_version']}, this is {VERSION}")


def attach_checkpoints(sim, scene, out: Path, role: str, files: list, extra: dict | None = None):
    """Add the checkpoint callback when the scene asks for one; returns the Checkpointer or None."""
    from coupler.schedules import TimeInterval

    interval = scene.run.checkpoint_interval
    if interval is None:
        return None
    roles = ("farfield", "sph") if role in ("farfield", "sph") else (role,)
    cp = Checkpointer(out, role, sim, files, scene, extra, roles)
    sim.callbacks.append((TimeInterval(interval), cp))
    return cp
