"""Run under ``mpiexec -n 2``: a coupled job whose output folder cannot be created on rank 1
only (as on a cluster whose second node does not see the path).

The failure is injected (``coupler.cli.create_output_folder`` raises a SceneError on rank 1),
so that one rank is refused while the other can go on: both ranks must exit 2, and rank 0
must say why, instead of waiting for rank 1 in a collective that rank 1 never reaches.
argv[1:] are the CLI arguments after ``run``.
"""
import sys

import coupler.cli
from coupler.cli import main
from coupler.schema import SceneError

create = coupler.cli.create_output_folder


def create_on_rank0_only(out, key="--out"):
    from mpi4py import MPI

    if MPI.COMM_WORLD.Get_rank() == 1:
        raise SceneError(key, str(out), "a folder that can be created (injected by the test)")
    create(out, key)


coupler.cli.create_output_folder = create_on_rank0_only
sys.exit(main(["run"] + sys.argv[1:]))
