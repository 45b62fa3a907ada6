"""coupler.cpu: the busy-machine advice (oversubscribed numba threads)."""
import time

from coupler.cpu import busy_cores, oversubscription_advice


def test_busy_cores_sees_a_spinning_process():
    import multiprocessing as mp

    def spin(stop_at):
        while time.time() < stop_at:
            pass

    p = mp.get_context("fork").Process(target=spin, args=(time.time() + 1.5,))
    p.start()
    try:
        time.sleep(0.2)
        busy = busy_cores(0.5)
    finally:
        p.join()
    import os

    assert busy is not None and 0.8 < busy <= (os.cpu_count() or 1) + 0.05   # one core spun the whole sample


def test_the_advice_names_the_threads_that_are_free():
    line = oversubscription_advice(0, 1.0, cores=2)
    assert line.startswith("1.0 of 2 cores are busy with other processes") and "--set run.threads=1" in line
    assert oversubscription_advice(0, 0.2, cores=2) is None     # an idle machine
    assert oversubscription_advice(1, 1.5, cores=2) is None     # the user chose the threads
    assert oversubscription_advice(0, 1.0, cores=1) is None
    assert "--set run.threads=6" in oversubscription_advice(0, 2.4, cores=8)
