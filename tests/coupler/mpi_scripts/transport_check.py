"""Run under ``mpiexec -n 2``: exercises coupler.transport. argv[1] is the case."""
import sys
import time

import numpy as np
from mpi4py import MPI

from coupler.transport import CouplingError, FrameReceiver, FrameSender, check_handshake

case = sys.argv[1]
comm = MPI.COMM_WORLD
rank = comm.Get_rank()
N, LEN, WINDOW = 200, 1000, 4

if rank == 0:
    s = FrameSender(comm, 1, WINDOW)
    try:
        mine = {"scene_sha256": "a" if case != "mismatch" else "b", "units": "SI", "nx": 2, "nz": 3,
                "x": [0.0, 1.0], "z": [0.0, 1.0, 2.0], "start_time": 0.0, "interval": 0.1}
        theirs = s.exchange_json(mine)
        check_handshake(mine, theirs)
        for n in range(N):
            if case == "fail" and n == 50:
                raise RuntimeError("far field blew up at step 50")
            s.send(np.full(LEN, float(n)))
            assert s.sent - 1 - s.acked <= WINDOW
        s.finish()
        print(f"rank0 sent {s.sent} frames, max in flight {WINDOW}")
    except CouplingError as exc:
        print(f"rank0 CouplingError: {exc}")
        sys.exit(3)
    except RuntimeError as exc:
        s.send_error(str(exc))
        print(f"rank0 failed: {exc}")
        sys.exit(3)
else:
    r = FrameReceiver(comm, 0, LEN)
    try:
        mine = {"scene_sha256": "a", "units": "SI", "nx": 2, "nz": 3, "x": [0.0, 1.0], "z": [0.0, 1.0, 2.0],
                "start_time": 0.0, "interval": 0.1}
        theirs = r.exchange_json(mine)
        check_handshake(mine, theirs)
        c0 = time.process_time()
        t0 = time.perf_counter()
        for n in range(N):
            if n % 40 == 0:
                time.sleep(0.2)  # the SPH side is busy; the far field must wait for credit
            buf = r.wait()
            assert buf[0] == n and buf.size == LEN, (buf[0], n)
            r.ack(int(buf[0]))
        r.finish()   # the far field waits for this before it exits
        print(f"rank1 received {r.received} frames in order; wait cpu/wall "
              f"{r.stats.cpu:.3f}/{r.stats.wall:.3f} s")
    except CouplingError as exc:
        print(f"rank1 CouplingError: {exc}")
        sys.exit(3)
