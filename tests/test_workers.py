"""Stopping a pool of worker processes (mgtool.util.workers.stop_pool)."""
import os
import sys
import signal
import time
from concurrent.futures import ProcessPoolExecutor

import pytest

from mgtool.util.workers import TERMINATE_WAIT, stop_pool


def _ignore_sigterm():
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _pid_then_sleep(seconds):
    time.sleep(seconds)
    return os.getpid()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_worker_that_ignores_sigterm_is_killed_well_inside_the_commands_grace():
    """A worker that does not end on SIGTERM (its interruption swallowed
    inside a library call) is killed after TERMINATE_WAIT: stop_pool returns
    in well under the 5 s a command has after a signal before it ends with
    nothing written (it waited up to 5 s a worker)."""
    ex = ProcessPoolExecutor(2, initializer=_ignore_sigterm)
    for _ in range(2):
        ex.submit(_pid_then_sleep, 30.0)
    procs = []
    for _ in range(100):  # both workers started
        procs = list(ex._processes.values())
        if len(procs) == 2 and all(p.is_alive() for p in procs):
            break
        time.sleep(0.05)
    time.sleep(0.3)  # the tasks are running
    t0 = time.monotonic()
    stop_pool(ex)
    took = time.monotonic() - t0
    assert took < TERMINATE_WAIT + 1.5 < 5.0, took
    assert len(procs) == 2 and all(_ended(p.pid) for p in procs)


def _ended(pid):
    """Whether the process ``pid`` has ended: gone, or a zombie not yet reaped
    (the executor's own thread may reap it, not the Process object we hold)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True
