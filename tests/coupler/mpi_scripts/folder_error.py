"""Run under ``mpiexec -n 2``: a coupled job that rank 1 alone cannot start (as on a cluster
whose second node does not see a path).

argv[1] says what rank 1 cannot do (the failure is injected):
- ``folder``: create the output folder (``coupler.cli.create_output_folder`` raises a
  SceneError on rank 1): both ranks must exit 2 and rank 0 must say why;
- ``scene``: load the scene (``coupler.cli._load`` raises on rank 1, before any collective):
  rank 0 must stop at the job's start with exit 3 once the meeting's timeout (shortened to
  5 s here) has passed, instead of waiting for rank 1 for ever.
argv[2:] are the CLI arguments after ``run``.
"""
import sys

from mpi4py import MPI

import coupler.cli
from coupler.cli import main
from coupler.schema import SceneError

RANK = MPI.COMM_WORLD.Get_rank()
create, load = coupler.cli.create_output_folder, coupler.cli._load


def create_on_rank0_only(out, key="--out"):
    if RANK == 1:
        raise SceneError(key, str(out), "a folder that can be created (injected by the test)")
    create(out, key)


def load_on_rank0_only(args):
    if RANK == 1:
        raise SceneError("scene", args.scene, "a scene file that can be read (injected by the test)")
    return load(args)


if sys.argv[1] == "folder":
    coupler.cli.create_output_folder = create_on_rank0_only
else:
    coupler.cli._load = load_on_rank0_only
    coupler.cli.START_MEETING_TIMEOUT_S = 5.0
sys.exit(main(["run"] + sys.argv[2:]))
