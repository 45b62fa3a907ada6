"""Run under ``mpiexec -n 2``: a coupled job whose SPH rank fails while it builds.

The failure is injected (``coupler.sph_run.build_sph_simulation`` raises), so the path a
real build-time failure takes is exercised whatever the load-time checks catch first:
the far-field rank must learn of it, even when it has sent all its frames by then, and
both ranks must exit with the failing rank's code. argv[1]: ``refuse`` (a SceneError:
exit 2) or ``crash`` (a RuntimeError: exit 3); argv[2:] are the CLI arguments after ``run``.
"""
import sys

import coupler.sph_run
from coupler.cli import main
from coupler.schema import SceneError


def fail(*args, **kwargs):
    if sys.argv[1] == "refuse":
        raise SceneError("sph.injected", 1, "injected by the test")
    raise RuntimeError("injected by the test")


coupler.sph_run.build_sph_simulation = fail
sys.exit(main(["run"] + sys.argv[2:]))
