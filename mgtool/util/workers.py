"""Worker processes, one place for the search and the sweep: a worker ends
with its parent (also on SIGKILL of the parent), and a pool is stopped at once
(what has not started is cancelled, the workers are ended) when a run is
interrupted."""
from __future__ import annotations

import os
import signal
import sys
import threading
import time


def die_with_parent(parent_pid: int | None = None, interval: float = 0.2) -> None:
    """Make this (worker) process end when its parent ends, also on SIGKILL
    of the parent: ``PR_SET_PDEATHSIG`` on Linux, and everywhere a daemon
    thread that polls :func:`os.getppid` every ``interval`` s (a process
    whose parent died is re-parented, so its parent PID changes)."""
    parent = os.getppid() if parent_pid is None else parent_pid
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(70)
            time.sleep(interval)
    if os.getppid() != parent:
        os._exit(70)
    threading.Thread(target=watch, name="mgtool-parent-watch", daemon=True).start()


#: seconds the workers of a stopped pool get, all together, to end on SIGTERM
#: before they are killed: well inside the command's own grace after a
#: signal (mgtool.cli.app, 5 s; at 5 s a worker each, a worker whose
#: interruption a CasADi call swallowed kept the parent past it, and the
#: run ended with nothing written)
TERMINATE_WAIT = 1.0


def stop_pool(ex):
    """Cancel what has not started and end the worker processes now: SIGTERM,
    and SIGKILL for those still running ``TERMINATE_WAIT`` s later (inside a
    long point: its record is not wanted anyway)."""
    procs = list(getattr(ex, "_processes", {}).values())  # no public handle on the processes
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.terminate()
        except (OSError, AttributeError):
            pass
    deadline = time.monotonic() + TERMINATE_WAIT
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
    for p in procs:
        if p.is_alive():
            try:
                p.kill()
            except (OSError, AttributeError):
                pass
    for p in procs:  # reaped
        p.join(1.0)


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (one of another user counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
