"""A pool worker's life bound to the process that started it.

A bake's pool workers are of no use once the bake is gone: nothing will read
their results. Yet a process whose parent is killed (SIGKILL: the OOM killer,
a CI timeout) is not told; it is re-parented and sleeps on, holding the
pipes it inherited (a shell pipeline around the bake never returns).

:func:`die_with_parent`, called first thing in each worker (by
:func:`start_worker`, the pool's initializer), ends the worker when its parent
ends:

- on Linux the kernel does it: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` asks for
  SIGKILL when the parent goes. The kernel sends it when the *thread* that
  started the worker ends; the pools here are started by the thread that
  runs the bake and outlive none of its work. The parent may have died
  before the request was made, so the worker then checks that its parent is
  still the one it was started by, and exits if not;
- elsewhere (or where prctl is refused) a daemon thread waits on the parent's
  sentinel (``multiprocessing.parent_process()``, a handle that becomes ready
  when the parent ends) and ends the worker then.

The resource tracker that multiprocessing starts beside the workers needs
nothing of this: it exits by itself once the bake and its workers, the last
holders of its pipe, are gone.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
EXIT_ORPHANED = 1  # the exit status of a worker that outlived its parent


def start_worker(parent: int) -> None:
    """A bake's pool worker's initializer: it ends with ``parent``, the bake (:func:`die_with_parent`),
    and leaves Ctrl-C to it, which stops the bake and the pool (without this, every worker would
    print its own KeyboardInterrupt).

    It lives in this small module so that a new worker runs it as soon as it has started, before
    it imports the baker (a second or more), which would leave that long a time in which a Ctrl-C
    prints the worker's traceback and a killed bake leaves the worker behind.
    """
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def die_with_parent(parent: int) -> str:
    """End this process when ``parent`` (its parent's pid) ends; returns how: "kernel" or "thread"."""
    if sys.platform.startswith("linux") and _ask_kernel(signal.SIGKILL):
        if os.getppid() != parent:  # the parent went before the kernel was asked: it will not signal now
            os._exit(EXIT_ORPHANED)
        return "kernel"
    _watch_parent()
    return "thread"


def _ask_kernel(sig: int) -> bool:
    """``prctl(PR_SET_PDEATHSIG, sig)``; False where libc or the call is not there."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent() -> None:
    """A daemon thread that ends this process when its multiprocessing parent ends."""
    import multiprocessing

    parent = multiprocessing.parent_process()
    if parent is None:  # not started by multiprocessing: nothing to wait on
        return

    def wait() -> None:
        parent.join()  # returns when the parent's sentinel is ready: the parent has ended
        os._exit(EXIT_ORPHANED)

    threading.Thread(target=wait, name="peopletex-parent-watch", daemon=True).start()
