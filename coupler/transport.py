"""MPI transport of interface frames between the far-field rank and the SPH rank.

Wire format (buffer, upper-case mpi4py calls): one frame is one contiguous float64
vector, :meth:`coupler.interface.InterfaceFrame.to_message`; its length follows
from the interface grid that the handshake fixes. Flow control is credit based: the SPH side acknowledges
the *index* n = (t - t0) / interval of the newest frame it received, and the far
field sends frame n only while n - acknowledged < ``window``, so memory stays
bounded on both sides whatever MPI's eager limit; indices (not counts) let a
restarted pair resume the protocol where their checkpoints left it.

Waiting never spins: every wait is ``Test``/``Iprobe`` with a short sleep (a
blocking ``Recv`` in MPICH busy-polls a whole core, which on a 2-core machine slows
the SPH kernels about 3x). Control messages share the same polling: ``ERROR``
(a rank failed; payload names rank, role and error) and ``DONE``.

Closing: the far field sends ``DONE`` with the time of its last frame, then waits for
its sends to complete and for the SPH rank's own ``DONE`` (sent when its run has ended
well) or its ``ERROR``. The SPH rank, done, first receives (and acknowledges) the frames
still on their way up to that time: a frame above MPI's eager limit (8-16 KB with the
mpich wheel, 22 KB at ``coupling.interface_dx = 0.01``) completes its send only when it
is received. Without the wait a short job whose frames all fit in MPI's eager buffers
let the far field exit 0 while the SPH rank had failed, and the SPH rank's error
message, never received, held its MPI_Finalize until the launcher killed it. A DONE
seen before the last frames (a large frame still in transit) is not taken for the end
of the frames: the SPH stops waiting only past the DONE's last frame time.
"""
from __future__ import annotations

import json
import time as _time
from dataclasses import dataclass

import numpy as np

from coupler.exit_codes import INTERRUPT_CODES

TAG_HANDSHAKE = 11
TAG_FRAME = 12
TAG_ACK = 13
TAG_ERROR = 14
TAG_DONE = 15

POLL_SLEEP = 2e-4  # s between polls of a wait
POLL_SLEEP_MAX = 5e-3


class CouplingError(RuntimeError):
    """The coupled job cannot go on: handshake mismatch, or the other rank failed.
    ``code``: the exit code for this rank (the failed peer's, when it sent one: a peer
    that refused the scene's input makes the whole job exit 2). ``from_peer``: raised
    because the peer reported its failure (nothing to tell it back)."""

    def __init__(self, message: str, code: int | None = None, from_peer: bool = False):
        super().__init__(message)
        self.code = code
        self.from_peer = from_peer


@dataclass
class WaitStats:
    """CPU-friendly waiting: how long and how often a rank waited."""

    wall: float = 0.0
    cpu: float = 0.0
    waits: int = 0

    def as_dict(self) -> dict:
        return dict(wait_wall_s=self.wall, wait_cpu_s=self.cpu, waits=self.waits)


def _sleep_poll(test, stats: WaitStats, check_error, timeout: float | None = None, what: str = ""):
    """Call ``test()`` until it returns a true value; sleep between tries, check for errors."""
    t0, c0 = _time.perf_counter(), _time.process_time()
    delay = POLL_SLEEP
    try:
        while True:
            result = test()
            if result:
                return result
            check_error()
            if timeout is not None and _time.perf_counter() - t0 > timeout:
                raise CouplingError(f"timed out after {timeout:.0f} s waiting for {what}")
            _time.sleep(delay)
            delay = min(delay * 1.5, POLL_SLEEP_MAX)
    finally:
        stats.wall += _time.perf_counter() - t0
        stats.cpu += _time.process_time() - c0
        stats.waits += 1


class Peer:
    """One side of the two-rank link: control messages and polling."""

    def __init__(self, comm, peer_rank: int, role: str):
        from mpi4py import MPI

        self.MPI = MPI
        self.comm = comm
        self.peer = peer_rank
        self.role = role
        self.stats = WaitStats()
        self.peer_done = False

    def check_error(self) -> None:
        MPI = self.MPI
        st = MPI.Status()
        if self.comm.Iprobe(source=self.peer, tag=TAG_ERROR, status=st):
            n = st.Get_count(MPI.BYTE)
            buf = bytearray(n)
            self.comm.Recv([buf, MPI.BYTE], source=self.peer, tag=TAG_ERROR)
            info = json.loads(buf.decode())
            how = "was" if info.get("code") in INTERRUPT_CODES else "failed:"   # an interrupt is no failure
            raise CouplingError(f"rank {info['rank']} ({info['role']}) {how} {info['error']}", info.get("code"),
                                from_peer=True)

    def send_error(self, message: str, code: int | None = None) -> None:
        """Tell the peer that this rank failed (non-blocking; waits at most 2 s for delivery);
        ``code``: the exit code the peer should report too (None: its own)."""
        MPI = self.MPI
        payload = json.dumps({"rank": self.comm.Get_rank(), "role": self.role, "error": message,
                              "code": code}).encode()
        req = self.comm.Isend([payload, MPI.BYTE], dest=self.peer, tag=TAG_ERROR)
        t0 = _time.perf_counter()
        while not req.Test() and _time.perf_counter() - t0 < 2.0:
            _time.sleep(1e-3)

    def exchange_json(self, obj: dict, timeout: float = 120.0) -> dict:
        """Symmetric non-blocking exchange of a small JSON document (the handshake)."""
        MPI = self.MPI
        payload = json.dumps(obj, sort_keys=True).encode()
        sreq = self.comm.Isend([payload, MPI.BYTE], dest=self.peer, tag=TAG_HANDSHAKE)
        st = MPI.Status()
        _sleep_poll(lambda: self.comm.Iprobe(source=self.peer, tag=TAG_HANDSHAKE, status=st),
                    self.stats, self.check_error, timeout, "the handshake")
        buf = bytearray(st.Get_count(MPI.BYTE))
        self.comm.Recv([buf, MPI.BYTE], source=self.peer, tag=TAG_HANDSHAKE)
        _sleep_poll(sreq.Test, self.stats, self.check_error, timeout, "the handshake")
        return json.loads(buf.decode())


def handshake_document(scene, grid, start_time: float, interval: float) -> dict:
    """What both ranks must agree on."""
    return {"scene_sha256": scene.hash, "units": "SI", "nx": int(grid.x.size), "nz": int(grid.z.size),
            "x": [float(v) for v in grid.x], "z": [float(v) for v in grid.z],
            "start_time": float(start_time), "interval": float(interval)}


def check_handshake(mine: dict, theirs: dict) -> None:
    """Raise the same message on both sides when the documents differ."""
    for key in ("scene_sha256", "units", "nx", "nz", "start_time", "interval", "x", "z"):
        a, b = mine.get(key), theirs.get(key)
        if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            same = np.allclose(a, b, rtol=0, atol=1e-12)
        else:
            same = a == b
        if not same:
            lo, hi = sorted([json.dumps(a)[:60], json.dumps(b)[:60]])
            raise CouplingError(f"handshake mismatch on '{key}': the two ranks have {lo} and {hi}; "
                                "start both ranks on the same scene file and --set overrides")


class FrameSender(Peer):
    """Far-field side: non-blocking sends, at most ``window`` unacknowledged frames."""

    __checkpoint_exclude__ = ("pending", "_ack_req", "_ack", "comm", "MPI", "stats", "peer_done")

    def __init__(self, comm, peer_rank: int, window: int, role: str = "farfield"):
        super().__init__(comm, peer_rank, role)
        self.window = window
        self.sent = 0
        self.last_time = float("nan")   # time stamp (element 0) of the newest frame sent
        self.acked = -1   # index of the newest frame the SPH side acknowledged
        self.pending: list = []   # (request, buffer) kept alive until complete
        self._ack = np.zeros(1, np.int64)
        self._ack_req = None
        self.bytes_sent = 0

    def _poll_acks(self) -> None:
        MPI = self.MPI
        while True:
            if self._ack_req is None:
                self._ack_req = self.comm.Irecv([self._ack, MPI.INT64_T], source=self.peer, tag=TAG_ACK)
            if self._ack_req.Test():
                self.acked = max(self.acked, int(self._ack[0]))
                self._ack_req = None
                continue
            break
        self.pending = [(r, b) for r, b in self.pending if not r.Test()]

    def send(self, buf: np.ndarray, index: int | None = None) -> None:
        """Send one frame; ``index`` is its frame number (default: frames sent so far)."""
        MPI = self.MPI
        index = self.sent if index is None else int(index)
        self._poll_acks()
        if index - self.acked >= self.window:
            _sleep_poll(lambda: (self._poll_acks(), index - self.acked < self.window)[1],
                        self.stats, self.check_error, None, "the SPH rank to consume frames")
        buf = np.ascontiguousarray(buf, np.float64)
        req = self.comm.Isend([buf, MPI.DOUBLE], dest=self.peer, tag=TAG_FRAME)
        self.pending.append((req, buf))
        self.last_time = float(buf[0])
        self.sent += 1
        self.bytes_sent += buf.nbytes

    def finish(self, timeout: float | None = None) -> None:
        """Send DONE, then wait (politely) for all sends to complete and for the SPH rank's
        DONE: it may still run for up to ``window`` frames, and it may fail in that time
        (its ERROR then raises a CouplingError here)."""
        MPI = self.MPI
        done = np.array([self.last_time], np.float64)
        req = self.comm.Isend([done, MPI.DOUBLE], dest=self.peer, tag=TAG_DONE)
        self.pending.append((req, done))

        def closed() -> bool:
            self._poll_acks()
            if not self.peer_done and self.comm.Iprobe(source=self.peer, tag=TAG_DONE):
                self.comm.Recv([np.zeros(1, np.float64), MPI.DOUBLE], source=self.peer, tag=TAG_DONE)
                self.peer_done = True
            return self.peer_done and not self.pending

        try:
            _sleep_poll(closed, self.stats, self.check_error, timeout, "the SPH rank to finish")
        finally:
            self.close()

    def close(self) -> None:
        """Cancel the posted acknowledgement receive (a run that stops early leaves one posted,
        and MPI_Finalize then reports a pending reference on the communicator)."""
        if self._ack_req is not None:
            self._ack_req.Cancel()
            self._ack_req.Wait()
            self._ack_req = None


class FrameReceiver(Peer):
    """SPH side: receives frames into a buffer on demand, acknowledging consumption."""

    __checkpoint_exclude__ = ("_req", "_buf", "comm", "MPI", "stats", "peer_done", "last_time")

    def __init__(self, comm, peer_rank: int, length: int, role: str = "sph"):
        super().__init__(comm, peer_rank, role)
        self.length = length
        self.received = 0
        self.newest_time = float("-inf")   # time stamp of the newest frame received
        self.last_time = None              # the far field's last frame time, from its DONE
        self._buf = np.empty(length, np.float64)
        self._req = None
        self.bytes_received = 0

    def poll(self) -> np.ndarray | None:
        """One frame if it has arrived, else None (never blocks)."""
        MPI = self.MPI
        if self._req is None:
            self._req = self.comm.Irecv([self._buf, MPI.DOUBLE], source=self.peer, tag=TAG_FRAME)
        if self._req.Test():
            self._req = None
            self.received += 1
            self.bytes_received += self._buf.nbytes
            self.newest_time = max(self.newest_time, float(self._buf[0]))
            return self._buf.copy()
        if self.last_time is None and self.comm.Iprobe(source=self.peer, tag=TAG_DONE):
            done = np.zeros(1, np.float64)
            self.comm.Recv([done, MPI.DOUBLE], source=self.peer, tag=TAG_DONE)
            self.last_time = float(done[0])
            self.peer_done = True
        return None

    def frames_ended(self) -> bool:
        """The far field said DONE and every frame up to its last one has arrived."""
        return self.last_time is not None and not self.newest_time < self.last_time

    def wait(self, timeout: float | None = None) -> np.ndarray:
        """The next frame; waits by polling with sleeps; raises if the peer is done or failed."""
        out = []

        def test():
            f = self.poll()
            if f is not None:
                out.append(f)
                return True
            if self.frames_ended():
                raise CouplingError("the far-field rank finished before sending the frame the SPH rank needs")
            return False

        _sleep_poll(test, self.stats, self.check_error, timeout, "the next far-field frame")
        return out[0]

    def ack(self, index: int) -> None:
        """Acknowledge the frame of number ``index`` (the newest received)."""
        MPI = self.MPI
        buf = np.array([index], np.int64)
        self.comm.Isend([buf, MPI.INT64_T], dest=self.peer, tag=TAG_ACK).Wait()

    def finish(self, index_of=None, timeout: float | None = 600.0) -> None:
        """Receive the frames still on their way (acknowledged by ``index_of(t)``, the frame
        number of time t, so that a far field still short of credit can send its last ones),
        then tell the far-field rank that this rank's run has ended well (it waits for this)."""
        MPI = self.MPI

        def drained() -> bool:
            while True:
                f = self.poll()
                if f is None:
                    break
                if index_of is not None:
                    self.ack(round(index_of(f[0])))
            return self.frames_ended()

        _sleep_poll(drained, self.stats, self.check_error, timeout, "the far field's last frames")
        req = self.comm.Isend([np.zeros(1, np.float64), MPI.DOUBLE], dest=self.peer, tag=TAG_DONE)
        _sleep_poll(req.Test, self.stats, self.check_error, 60.0, "the far-field rank to take the DONE")

    def close(self) -> None:
        if self._req is not None:
            self._req.Cancel()
            self._req.Wait()
            self._req = None
