"""``python -m coupler.output.repair FILE``: rewrite a particles file that a process killed
while writing it left damaged (``coupler.output.h5part.readable_steps``) with every step
that still opens, for ParaView and VisIt, which list the file's steps and stop at the
damage. The file is replaced through a new one renamed over it; one that is whole is left
as it is."""
from __future__ import annotations

import sys

from coupler.exit_codes import EXIT_BAD_INPUT, EXIT_STOPPED
from coupler.output.h5part import readable_steps, rebuild


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m coupler.output.repair FILE.h5part", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        steps, problem = readable_steps(args[0])
    except OSError as exc:   # empty (killed while created), missing, not HDF5: no step to keep
        print(f"{args[0]}: does not open as HDF5 ({exc}); nothing to repair from", file=sys.stderr)
        return EXIT_BAD_INPUT
    if problem is None:
        print(f"{args[0]}: all {len(steps)} steps open; nothing to repair")
        return 0
    from coupler.output.space import DiskFullError

    try:
        kept = rebuild(args[0])
    except DiskFullError as exc:
        print(f"{args[0]}: {problem}; not rewritten: {exc}", file=sys.stderr)
        return EXIT_STOPPED   # a full disk, as a run's
    print(f"{args[0]}: {problem}; rewritten with its {kept} readable steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
