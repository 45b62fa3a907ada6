"""Command line: ``wavecouple run | check | report``.

The only module that reads argv, prints to the terminal and touches
``MPI.COMM_WORLD``. Exit codes (``coupler.exit_codes``): 0 success, 2 bad input (scene,
file, flag), 3 a run that stopped (instability, particle guard, failed rank), 130 Ctrl-C,
143 SIGTERM, 141 a closed output pipe.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from coupler.measure import BUDGET_S, MIN_STEPS
from coupler.schema import ABSENT, SceneError

from coupler.exit_codes import (EXIT_BAD_INPUT, EXIT_STOPPED, forget_signals, handle_signals, interruption,
                                 raise_if_signalled, stopped)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse exits 2 already; keep its message short
        self.print_usage(sys.stderr)
        print(f"wavecouple: error: {message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def wave_summary(scene) -> dict | None:
    """The scene's wave against the highest steady wave of its length and depth
    (``potential_flow.waves.limiting_height``) at the wavelength the scene's validation
    limits H by (``coupler.scene.limit_wavelength``). None for a scene without ``[wave]``."""
    from coupler.scene import limit_wavelength
    from potential_flow.waves import limiting_height, ursell_number

    w = scene.wave
    if w is None:
        return None
    L = limit_wavelength(w)
    hlim = limiting_height(w.depth, L)
    return {"height": w.height, "length": L, "limiting_height": hlim,
            "fraction_of_limit": w.height / hlim, "ursell": ursell_number(w.height, w.depth, L)}


_EXIT_CODES = """exit codes: 0 done; 2 bad input (scene key, file, option), before any work; 3 a run that
stopped (instability, particle guard, failed MPI rank), outputs so far readable; 130 Ctrl-C;
143 SIGTERM; 141 the output pipe closed early (| head)"""

_SET_HELP = ("override a scene key with a TOML value (repeatable): farfield.order=4, gauges.x=[1.0,2.5]; "
             "KEY=default takes the key's default; every key: docs/scene_keys.md")


def _parser() -> argparse.ArgumentParser:
    from coupler.scene import VERSION

    p = _Parser(prog="wavecouple", description="Coupled potential-flow / SPH wave simulations",
                epilog=_EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"wavecouple {VERSION}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run what the scene holds", epilog=_EXIT_CODES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("scene", help="scene file (TOML), e.g. configs/coupled_stokes2.toml")
    r.add_argument("--out", default=None, help="output folder (default runs/<scene name>, under the current folder)")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help=_SET_HELP)
    r.add_argument("--quiet", action="store_true",
                   help="no progress bar and no list of what is built; advice, errors and the closing summary "
                        "still print")
    r.add_argument("--restart", default=None, metavar="DIR",
                   help="resume the run in DIR from its newest checkpoint: give the same scene file and --set "
                        "overrides as the run that wrote DIR (which needed run.checkpoint_interval; any other "
                        "scene is refused), and for an MPI job the same mpiexec")
    c = sub.add_parser("check", help="validate and print the resolved scene and a cost estimate",
                       epilog=_EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("scene", help="scene file (TOML)")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help=_SET_HELP)
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.add_argument("--measure", action="store_true",
                   help=f"also build the scene's models, time their steps on this machine ({BUDGET_S:g} s a part, at "
                        f"least {MIN_STEPS} steps; a first run after an install compiles numba's kernels first) and "
                        "estimate the wall time from those (its output files go to a scratch folder, removed after)")
    c.add_argument("--measure-seconds", type=float, default=None, metavar="SECONDS",
                   help="--measure, timing each part for SECONDS instead (a longer probe, a steadier median)")
    c.add_argument("--tolerance", action="append", default=[], metavar="METRIC=VALUE",
                   help="suggest measured settings that meet a tolerance (repeatable), those measured with the "
                        "scene's kind of wave source first, each group cheapest first in core-seconds: "
                        "amplitude (first-harmonic amplitude error, relative: 0.05 = 5 %%), phase (degrees), "
                        "drift (depth-averaged buffer drift error, relative)")
    rep = sub.add_parser("report", help="figures and a summary table from run folders")
    rep.add_argument("dirs", nargs="+", help="run folders (the --out of wavecouple run)")
    rep.add_argument("--out", default=None, help="figure folder (default: the first run folder)")
    return p


def _fail(message: str, code: int) -> int:
    print(f"wavecouple: {message}", file=sys.stderr)
    return code


def _parse(argv):
    """argparse, with one more message: ``--set sph.dp 0.02`` (a space for the '=') left
    '0.02' over, and argparse alone names neither --set nor the KEY=VALUE form."""
    words = list(sys.argv[1:] if argv is None else argv)
    for i, word in enumerate(words[:-1]):   # before argparse: it would take the value for the scene
        if word == "--set" and "=" not in words[i + 1]:
            key = words[i + 1]
            value = words[i + 2] if i + 2 < len(words) else "VALUE"
            raise SceneError("--set", key, f"KEY=VALUE in one word, without spaces: --set {key}={value}")
    parser = _parser()
    args, extra = parser.parse_known_args(argv)
    if extra:   # the subcommand's usage, not the top level's
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        sub.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    return args


#: 128 + SIGPIPE: what a shell reports for a tool whose reader closed the pipe
EXIT_BROKEN_PIPE = 141


def main(argv: list[str] | None = None) -> int:
    """The ``wavecouple`` command; returns its exit code. A reader that closes the pipe early
    (``wavecouple check SCENE | head -1``) ends it quietly with 141, as SIGPIPE ends a
    shell tool, not with a BrokenPipeError traceback."""
    try:
        code = _main(argv)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        try:   # the interpreter's own flush at exit would raise again
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE


def _check_numba_threads() -> None:
    """numba refuses a NUMBA_NUM_THREADS that is not a positive integer with a traceback
    when it is imported (0 and -1), or warns and ignores it (``abc``): refuse it first."""
    text = os.environ.get("NUMBA_NUM_THREADS")
    if text is None:
        return
    try:
        ok = int(text.strip()) > 0
    except ValueError:
        ok = False
    if not ok:
        raise SceneError("NUMBA_NUM_THREADS", text, "a positive integer, the most threads numba may start "
                                                    "(unset it for all cores; run.threads picks fewer)")


def _main(argv: list[str] | None) -> int:
    try:
        args = _parse(argv)
    except SceneError as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    if args.command in ("run", "check"):
        try:   # a bad WAVECOUPLE_GATHERS or NUMBA_NUM_THREADS is refused before any work, like a bad key
            _check_numba_threads()
            from coupler.gathers import setting

            setting()
        except SceneError as exc:
            return _fail(str(exc), EXIT_BAD_INPUT)
    forget_signals()   # a signal that stopped an earlier command in this process is not this one's
    if argv is None:    # the console script: SIGTERM stops a run as Ctrl-C does
        handle_signals()
    try:
        if args.command == "check":
            return cmd_check(args)
        if args.command == "run":
            return cmd_run(args)
        if args.command == "report":
            return cmd_report(args)
    except SceneError as exc:
        if getattr(args, "json", False):   # check --json: a tool reading stdout gets the refusal too
            value = None if exc.value is ABSENT else exc.value
            print(json.dumps({"error": {"key": exc.key, "value": value, "allowed": exc.allowed,
                                        "message": str(exc)}}, indent=2, default=str))
        return _fail(str(exc), EXIT_BAD_INPUT)
    except MemoryError as exc:
        return _fail(f"out of memory ({exc or 'an allocation failed'}): the scene needs more than this machine "
                     "can give; `wavecouple check SCENE` prints its memory estimate", EXIT_STOPPED)
    except (KeyboardInterrupt, Exception) as exc:   # before the time loop (loading, advice,
        stop = interruption(exc)   # building); the loop itself reports the time it stopped at
        if stop is None and type(exc).__name__ == "DiskFullError":   # a restart rewriting a damaged file
            return _fail(f"{exc} (while starting up, before the time loop)", EXIT_STOPPED)
        if stop is None:
            raise
        code, what = stop
        return _fail(f"{what} while starting up, before the time loop", code)
    return EXIT_BAD_INPUT


def _load(args):
    from coupler.scene import load_scene, sections_added_by

    from coupler.coupled import check_kinematics_file

    scene = load_scene(args.scene, args.overrides)
    if scene.farfield is None and scene.sph is None:   # check refuses what run would refuse
        raise SceneError("scene", args.scene, "a scene with a [farfield] or an [sph] section (or both): this one "
                                              "has neither, so there is nothing to run")
    check_kinematics_file(scene)
    from coupler.cost import memory_refusal, sph_particle_counts
    from sph.config import track_id_error

    too_big = memory_refusal(scene)
    if too_big is not None:
        raise too_big
    if scene.sph is not None and scene.sph.track_ids:   # before any folder or rank exists
        bad_id = track_id_error(scene.sph.track_ids, sph_particle_counts(scene.sph)["total"])
        if bad_id is not None:
            raise bad_id
    for section in sections_added_by(args.scene, args.overrides):
        what = ""
        if section in ("farfield", "sph"):
            what = f", and the run builds a {'far field' if section == 'farfield' else 'SPH subdomain'} it did not"
            if section == "farfield" and scene.sph is not None and scene.sph.inlet != "none":
                what += " (the SPH inlet is then fed by it instead of the analytic wave)"
        print(f"wavecouple: note: --set adds a [{section}] section that {args.scene} does not have; its other "
              f"keys take their defaults{what}", file=sys.stderr)
    return scene


def cmd_check(args) -> int:
    from coupler.build import advice, damping_reflection_of, plan
    from coupler.cost import PROCESS_BASE_MB, farfield_cost, first_run_compile_s, sph_cost

    if args.measure_seconds is not None and not 0 < args.measure_seconds < math.inf:
        raise SceneError("--measure-seconds", args.measure_seconds, "a finite number of seconds > 0")
    scene = _load(args)
    gathers = _choose_gathers(scene)   # before anything compiles (--measure)
    refl = damping_reflection_of(scene)
    report = {"scene": scene.to_dict(), "builds": plan(scene), "advice": advice(scene, refl),
              "wave": wave_summary(scene), "compile_s": first_run_compile_s(scene)}
    if scene.farfield is not None:
        report["farfield"] = farfield_cost(scene) | {"layout": scene.farfield_layout()}
    if scene.sph is not None:
        report["sph"] = sph_cost(scene)
        report["sph"]["damping_reflection"] = None if refl is None else refl.coefficient
    if args.measure or args.measure_seconds is not None:
        # the probe times the scene's threads as they are: on a busy machine that is the setting
        # the run's own advice would warn against, so check says it too (before the probe's time)
        report["advice"] += _busy_machine_advice(scene)
        try:
            _measure(scene, report, BUDGET_S if args.measure_seconds is None else args.measure_seconds)
        except Exception as exc:   # a guard or an instability within the probe's few steps
            if stopped(exc):
                return _fail(f"--measure: the probe stopped, as the run would: {exc}", EXIT_STOPPED)
            raise
    if args.tolerance:
        from coupler.tolerance import suggest

        report["suggestions"] = suggest(scene, args.tolerance)
    from coupler.build import resolved_by_rule

    rules = resolved_by_rule(scene, report["farfield"]["dt"] if "farfield" in report else None)
    report["resolved"] = {sec: {k: {"value": v, "rule": r} for k, (v, r) in keys.items()}
                          for sec, keys in rules.items()}
    from coupler.scene import key_origins

    origins = key_origins(args.scene, args.overrides)
    report["set_by"] = {sec: {k: origins.get(sec, {}).get(k, "default") for k in table}
                        for sec, table in report["scene"].items()}
    if gathers is not None:
        report["numba_gathers"] = gathers.record()
    if args.json:
        print(json.dumps(report, indent=2, default=float))
        return 0
    print(f"scene '{scene.name}' is valid (sha256 {scene.hash[:12]})")
    import dataclasses

    for sec, table in report["scene"].items():
        print(f"[{sec}]")
        for k, v in table.items():   # the file's own values unmarked
            by = report["set_by"][sec][k]
            print(f"  {k} = {v!r}" + ("" if by == "file" else f"  ({by})"))
        unset = [f.name for f in dataclasses.fields(getattr(scene, sec)) if f.name not in table]
        for k in unset:   # None: resolved by a rule (docs/scene_keys.md)
            if k in rules.get(sec, {}):
                value, rule = rules[sec][k]
                print(f"  {k} = {value:.6g}  (not set; by rule: {rule})")
        off = [k for k in unset if k not in rules.get(sec, {})]
        if off:
            print(f"  (not set, off: {', '.join(off)})")
    for sec in rules:   # a rule's value in a section the scene leaves out ([coupling])
        if sec not in report["scene"]:
            print(f"[{sec}]  (not in the scene; by rule)")
            for k, (value, rule) in rules[sec].items():
                print(f"  {k} = {value:.6g}  ({rule})")
    w = report["wave"]
    if w is not None:
        kind = "linear" if scene.wave.theory == "airy" else "nonlinear"
        print(f"wave: H = {w['height']:.4g} m, L ~ {w['length']:.4g} m ({kind}, from the theory), "
              f"{100 * w['fraction_of_limit']:.1f} % of "
              f"the highest steady wave ({w['limiting_height']:.4g} m at this L), Ursell number {w['ursell']:.3g}")
    print("builds:")
    for line in report["builds"]:
        print(f"  - {line}")
    if "farfield" in report:
        f = report["farfield"]
        lay = f["layout"]
        print(f"far field: domain {lay['length']:.3f} m (generation {lay['generation']:.3f} m, absorption "
              f"{lay['absorption']:.3f} m; length from {lay['sized_by']}), L = {lay['wavelength']:.4f} m (linear, sizes dx and "
              "the zones)")
        print(f"  grid {f['nx']} x {f['nz']} = {f['points']} points, dx = {f['dx']:.4g} m, dt = {f['dt']:.4g} s, "
              f"{f['steps']} steps")
        print(f"  expected wall time ~{f['wall_s']:.1f} s, memory ~{f['memory_mb']:.0f} MB "
              f"(+ ~{PROCESS_BASE_MB / 1000:.1f} GB for the Python process)")
        if "measured" in f:
            print(f"  {_measured_line(f['measured'], f['wall_s'])}")
        if scene.sph is not None and scene.coupling is not None and scene.coupling.transport != "file":
            from coupler.coupled import exchange_interval

            print(f"  interface frames every {exchange_interval(scene, f['dt']):.4g} s "
                  f"({'coupling.exchange_interval' if scene.coupling.exchange_interval else 'the far-field step'})")
    if "sph" in report:
        s = report["sph"]
        n = s["particles"]
        print(f"SPH: {n['total']} particles ({n['fluid']} fluid, {n['boundary']} boundary, {n['buffer']} buffer), "
              f"h = {s['h']:.4g} m, c0 = {s['c0']:.3g} m/s")
        span = f" from t = {s['start_s']:.1f} s" if s["start_s"] > 0 else ""
        print(f"  dt ~{s['dt']:.3g} s, ~{s['steps']} steps{span}, expected wall time ~{s['wall_s']:.0f} s "
              f"on {s['threads']} thread{'s' if s['threads'] > 1 else ''}, memory ~{s['memory_mb']:.0f} MB (+ ~{PROCESS_BASE_MB / 1000:.1f} GB for the Python process)")
        if "measured" in s:
            print(f"  {_measured_line(s['measured'], s['wall_s'])}")
        if gathers is not None:
            print(f"  numba kernels {'with' if gathers.gathers else 'without'} gather instructions ({gathers.why}; "
                  "WAVECOUPLE_GATHERS=auto|on|off)")
        if s["damping_reflection"] is not None:
            print(f"  damping zone reflects ~{100 * s['damping_reflection']:.1f} % of the wave amplitude "
                  "(linear theory)")
    if "measured_job_s" in report:
        print(f"measured on this machine: the job takes ~{report['measured_job_s']:.0f} s of wall time "
              f"({_JOB_SUM[report['measured_job_sum']]}; the process's start-up not included)")
    if report["compile_s"]:
        print(f"first run: numba's cache holds no kernels of this build yet (this source, these CPU features), "
              f"so this run also compiles them (~{report['compile_s']:.0f} s more, once)")
    for line in report["advice"]:
        print(f"advice: {line}")
    for line in report.get("suggestions", []):
        print(f"suggestion: {line}")
    return 0


_JOB_SUM = {"max": "two MPI ranks side by side: the slower part sets the pace",
            "sum": "one process: the parts' times added", "one": "its one part"}


def _measure(scene, report, budget_s: float) -> None:
    """``check --measure``: each part's probe (:mod:`coupler.measure`) under report[part]["measured"],
    and the job's total under report["measured_job_s"]."""
    from coupler.build import builds_farfield
    from coupler.cost import COMPILE_S, numba_cache_present, run_threads
    from coupler.measure import measure_farfield, measure_sph, whole_job_s

    def announce(part: str, package: str) -> None:   # information, not a problem: no "wavecouple:" prefix
        first = ("" if numba_cache_present(package) else
                 f", after numba compiles its kernels: none of this build cached, ~{COMPILE_S[package]:g} s on the calibration "
                 "machine, several times that on a slow one")
        print(f"measure: timing {part} ({budget_s:g} s{first})", file=sys.stderr)

    ff = sp = None
    if builds_farfield(scene):
        announce("the far field's steps", "potential_flow")
        ff = report["farfield"]["measured"] = measure_farfield(scene, report["farfield"]["steps"], budget_s)
    if "sph" in report:
        announce("the SPH steps", "sph")
        span = scene.run.duration - report["sph"]["start_s"]
        dt = report["farfield"]["dt"] if "farfield" in report else None
        sp = report["sph"]["measured"] = measure_sph(scene, report["sph"]["steps"], run_threads(scene), span,
                                                     budget_s, farfield_dt=dt)
    report["measured_job_s"], report["measured_job_sum"] = whole_job_s(scene, ff, sp)


def _measured_line(m: dict, estimate_s: float) -> str:
    return (f"measured: {1e3 * m['step_s']:.3g} ms a step (median of {m['steps_timed']} after "
            f"{m['warmup_steps']} warm-up steps of {m['warmup_s']:.2g} s), build {m['build_s']:.2g} s, "
            f"outputs {m['outputs_s']:.2g} s ({m['output_calls']} writes): ~{m['wall_s']:.0f} s on this "
            f"machine, {m['wall_s'] / estimate_s:.2g} x the estimate above")


def output_folder(text: str | None, scene_name: str) -> Path:
    """``--out`` (default runs/<scene name>); a path that cannot be a folder is refused
    before any work."""
    if text is not None and not text.strip():
        raise SceneError("--out", text, "a folder path (leave --out out for runs/<scene name>)")
    out = Path(text) if text is not None else Path("runs") / scene_name
    if out.exists() and not out.is_dir():
        raise SceneError("--out", str(out), "a folder; this path is a file")
    return out


def create_output_folder(out: Path, key: str = "--out") -> None:
    """Create the run folder (``key``: the option that named it, for the message)."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SceneError(key, str(out), f"a folder that can be created ({exc.strerror})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise SceneError(key, str(out), "a folder this user can write to")


def cmd_run(args) -> int:
    if args.restart is not None:
        if not Path(args.restart).is_dir():
            raise SceneError("--restart", args.restart, "an existing run folder with checkpoints")
        if args.out is not None and Path(args.out).resolve() != Path(args.restart).resolve():
            raise SceneError("--out", args.out, "left out with --restart: a restarted run writes on into "
                                                "its --restart folder")
    scene = _load(args)
    _choose_gathers(scene)   # before numba compiles anything
    out = output_folder(args.out, scene.name) if args.restart is None else Path(args.restart)
    progress = scene.run.progress and not args.quiet
    if scene.run.threads:   # on every rank of an MPI run too
        import numba

        numba.set_num_threads(min(scene.run.threads, numba.config.NUMBA_NUM_THREADS))
    if scene.coupling is not None and scene.coupling.transport == "mpi":
        return _run_mpi(scene, out, progress, args)   # creates the folder once the ranks are right
    ranks, rank = launched_ranks()
    if ranks > 1:   # every rank would run the whole scene and write the same files
        transport = scene.coupling.transport if scene.coupling is not None else None
        what = (f"coupling.transport = {transport!r} runs in one process" if transport is not None
                else "a scene without [coupling] runs in one process")
        fix = ("; set coupling.transport = 'mpi' (--set coupling.transport=mpi) for a two-rank coupled job"
               if scene.coupling is not None and scene.farfield is not None else "")
        message = (f"started on {ranks} MPI ranks, but {what}: each rank would run it and write the "
                   f"same files in {out}. Run it without mpiexec{fix}")
        return _fail(message, EXIT_BAD_INPUT) if rank == 0 else EXIT_BAD_INPUT
    create_output_folder(out, "--out" if args.restart is None else "--restart")
    _fresh_folder(out, args)
    return _run_scene(scene, out, progress, restart=args.restart, quiet=args.quiet)


#: how long a rank of an MPI job waits for the other at the job's start (s), as for the handshake
START_MEETING_TIMEOUT_S = 120.0


class PeerMissing(RuntimeError):
    """The other rank of an MPI job did not reach the job's start."""


def _meet_every_rank(comm, timeout_s: float) -> None:
    """A barrier polled with a timeout (the coupling's own polling wait,
    :func:`coupler.transport._sleep_poll`): a rank that stopped before the job's first
    collective (a scene file or folder one node cannot read, refused there alone) would
    otherwise leave the other waiting in it for ever."""
    from coupler.transport import CouplingError, WaitStats, _sleep_poll

    try:
        _sleep_poll(comm.Ibarrier().Test, WaitStats(), lambda: None, timeout_s, "the other rank")
    except CouplingError:
        raise PeerMissing(f"the other rank did not reach the start of the job within {timeout_s:.0f} s: it "
                          f"stopped before (its own message says why), or it is slower than that to start") from None


def _create_output_folder_on_every_rank(out: Path, key: str, comm) -> None:
    """:func:`create_output_folder` on every rank (mkdir with exist_ok), and every rank learns
    whether any failed: a rank whose folder cannot be created (a node that does not see the
    path) raises on every rank with that rank's reason, so that no rank goes on to wait for it
    in a collective it never reaches (rank 0 used to wait in :func:`_fresh_folder`'s broadcast
    until the launcher was killed). The ranks first meet with a timeout
    (:func:`_meet_every_rank`), for a rank that stopped earlier still."""
    reason = None
    try:
        create_output_folder(out, key)
    except SceneError as exc:
        reason = (exc.key, exc.value, f"{exc.allowed}, on every rank of the job; rank {comm.Get_rank()} could not")
    _meet_every_rank(comm, START_MEETING_TIMEOUT_S)
    failed = [r for r in comm.allgather(reason) if r is not None]
    if failed:
        raise SceneError(*failed[0])


def _fresh_folder(out: Path, args, comm=None) -> None:
    """A fresh run's folder (``--restart`` absent): an earlier run's checkpoints there are
    deleted when that run completed and refused when it did not
    (:func:`coupler.restart.clear_for_fresh_run`). Over MPI rank 0 decides and every rank
    gets its verdict, so that no rank reads the folder after another has started writing."""
    if args.restart is not None:
        return
    from coupler.restart import clear_for_fresh_run

    verdict = None
    if comm is None or comm.Get_rank() == 0:
        try:
            verdict = ("ok", clear_for_fresh_run(out))
        except SceneError as exc:
            verdict = ("refused", (exc.key, exc.value, exc.allowed))
        except OSError as exc:   # a checkpoint that cannot be deleted; over MPI no rank may be left waiting
            verdict = ("refused", ("--out", str(out), f"a folder whose earlier run's checkpoints this user can "
                                                      f"delete ({exc})"))
    if comm is not None:
        verdict = comm.bcast(verdict, root=0)
    kind, what = verdict
    if kind == "refused":
        raise SceneError(*what)
    if what and (comm is None or comm.Get_rank() == 0):
        print(f"wavecouple: {what}", file=sys.stderr)


def _choose_gathers(scene):
    """coupler.gathers' choice for a scene with SPH (whose neighbour loop gathers); None
    for a far-field scene, which builds no SPH kernels and runs the same either way."""
    if scene.sph is None:
        return None
    from coupler.gathers import choose

    return choose()


def launched_ranks() -> tuple[int, int]:
    """(ranks, this rank) of the MPI launch this process belongs to, read from the launcher's
    environment (MPICH/Hydra and Slurm: PMI_SIZE, PMI_RANK; Open MPI: OMPI_COMM_WORLD_*), so
    that a one-process scene need not initialise MPI to find out; (1, 0) outside mpiexec."""
    for size_key, rank_key in (("PMI_SIZE", "PMI_RANK"), ("OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_RANK")):
        try:
            return int(os.environ[size_key]), int(os.environ.get(rank_key, 0))
        except (KeyError, ValueError):
            continue
    return 1, 0


def _run_mpi(scene, out, progress, args) -> int:
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    if comm.Get_size() == 1:
        if scene.coupling.fallback:
            print("wavecouple: coupling.transport = 'mpi' started on one rank: running in-process instead "
                  "(start with `mpiexec -n 2 wavecouple run ...` for two ranks, or set coupling.fallback = false)",
                  file=sys.stderr)
            from dataclasses import replace

            scene = replace(scene, coupling=replace(scene.coupling, transport="inprocess"))
            create_output_folder(out, "--out" if args.restart is None else "--restart")
            _fresh_folder(out, args)
            return _run_scene(scene, out, progress, restart=args.restart, quiet=args.quiet)   # in-process checkpoints
        return _fail("coupling.transport = 'mpi' needs two ranks: start it with "
                     "`mpiexec -n 2 wavecouple run SCENE` (the venv's .venv/bin/mpiexec), or set "
                     "coupling.transport = 'inprocess', or coupling.fallback = true to run in one process "
                     "when started without mpiexec", EXIT_BAD_INPUT)
    from coupler.mpi_run import run_mpi

    if comm.Get_size() == 2:   # a third rank is refused by run_mpi
        try:
            _create_output_folder_on_every_rank(out, "--out" if args.restart is None else "--restart", comm)
            _fresh_folder(out, args, comm)
        except SceneError as exc:   # rank 0 says it, once
            return _fail(str(exc), EXIT_BAD_INPUT) if comm.Get_rank() == 0 else EXIT_BAD_INPUT
        except PeerMissing as exc:   # only a rank that got here says it
            return _fail(f"rank {comm.Get_rank()}: {exc}", EXIT_STOPPED)
        if comm.Get_rank() == 0:   # what is built and the advice, once, as a run in one process prints them
            from coupler.build import advice, plan

            if not args.quiet:
                for line in plan(scene):
                    print(f"builds: {line}", file=sys.stderr)
            for line in advice(scene):
                print(f"wavecouple: advice: {line}", file=sys.stderr)
    return run_mpi(scene, out, progress, comm, restart=args.restart)


#: the SPH estimate (s) from which a run samples the machine's load first (0.25 s)
BUSY_CHECK_MIN_WALL_S = 10.0


def _busy_machine_advice(scene) -> list[str]:
    """coupler.cpu's advice for a one-process run with SPH threads on every core while
    other processes keep a core busy (an MPI job's own far-field rank would count)."""
    if scene.sph is None or scene.run.threads != 0:
        return []
    from coupler.cost import sph_cost
    from coupler.cpu import busy_cores, oversubscription_advice

    if sph_cost(scene)["wall_s"] < BUSY_CHECK_MIN_WALL_S:
        return []
    line = oversubscription_advice(scene.run.threads, busy_cores())
    return [line] if line else []


def _run_scene(scene, out, progress, restart: str | None = None, quiet: bool = False) -> int:
    """Run a single-process scene; print what is built (unless ``quiet``), then the summary line."""
    from coupler import run_status
    from coupler.build import advice, build_simulation, plan
    from coupler.restart import attach_checkpoints, common_checkpoint_time, output_files, restore

    if restart is not None:   # refused before the plan and the build
        from coupler.restart import check_checkpoint, checkpoints

        out = Path(restart)
        key = common_checkpoint_time(out, ("inprocess",))
        check_checkpoint(checkpoints(out)["inprocess"][key], scene, out)
    if not quiet:   # what is built is information, not a message about a problem: no "wavecouple:" prefix
        for line in plan(scene):
            print(f"builds: {line}", file=sys.stderr)
    for line in advice(scene) + _busy_machine_advice(scene):
        print(f"wavecouple: advice: {line}", file=sys.stderr)
    run_status.begin(out, scene.hash, restarted=restart is not None)
    try:
        with output_files(resume=restart is not None) as files:
            sim, summary = build_simulation(scene, out, progress)
        attach_checkpoints(sim, scene, out, "inprocess", files)
        if restart is not None:
            t = restore(out, "inprocess", key, sim, files, scene)
            print(f"wavecouple: restarted from the checkpoint at t = {t:.6g} s in {out}", file=sys.stderr)
        raise_if_signalled()   # a signal whose exception the build's C callbacks swallowed
    except (KeyboardInterrupt, Exception) as exc:   # _main says what stopped it
        stop = interruption(exc)
        run_status.end(out, "interrupted" if stop else "stopped", None,
                       f"{stop[1] if stop else type(exc).__name__} while starting up")
        raise
    try:
        sim.run()
    except (KeyboardInterrupt, Exception) as exc:
        stop = interruption(exc)
        if stop is not None:
            code, what = stop
            at = f" at t = {sim.model.time:.4f} s"
            t_ff = sim.farfield_time() if hasattr(sim, "farfield_time") else None
            if t_ff is not None:   # beside an in-process far field, whose clock runs on while the SPH waits
                at = f"; the SPH at t = {sim.model.time:.4f} s"
                if abs(t_ff - sim.model.time) > 1e-9:
                    what = f"{what}; the far field had reached t = {t_ff:.4f} s"
            run_status.end(out, "interrupted", sim.model.time, what)
            return _fail(f"{what}{at}; outputs so far are in {out}", code)
        if stopped(exc):
            run_status.end(out, "stopped", sim.model.time, str(exc))
            return _fail(f"run stopped: {exc}; outputs so far are in {out}", EXIT_STOPPED)
        # a defect: its traceback shows, and run_info.json no longer says "running" (the
        # MPI ranks mark it so too)
        run_status.end(out, "stopped", sim.model.time, f"{type(exc).__name__}: {exc}")
        raise
    run_status.end(out, "completed")
    print(summary(sim))
    print(f"outputs in {out}")
    return 0


def cmd_report(args) -> int:
    from coupler.report import make_report

    dirs = [Path(d) for d in args.dirs]
    for d in dirs:
        if not d.is_dir():
            raise SceneError("report DIR", str(d), "an existing run folder")
        if not ((d / "run_info.json").exists() or any(d.glob("*.nc")) or any(d.glob("*.h5part"))):
            raise SceneError("report DIR", str(d), "a run folder: this one holds no run_info.json and no "
                                                   "output files (*.nc, *.h5part)")
    out = Path(args.out) if args.out else dirs[0]
    for line in make_report(dirs, out):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
