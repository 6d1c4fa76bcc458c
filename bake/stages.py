"""Work on a background thread, in order: the bake's per-frame pipeline stages.

OpenCV releases the GIL inside its calls (decoding, DNN forward passes,
filters), so a chain of stages, each on its own thread and each a bounded
queue ahead of the next, keeps both cores of a small machine busy while every
stage still sees the frames in order (a stage may keep state from one frame
to the next, such as which person it is tracking).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any


class _Failure:
    """An exception raised on a stage's thread, carried to the consumer."""

    def __init__(self, exc: BaseException):
        self.exc = exc


def _close(it) -> None:
    """Close a generator (finishing its ``finally`` blocks) where it is one."""
    close = getattr(it, "close", None)
    if close is not None:
        close()


def run_ahead(items: Iterable, fn: Callable[[Any], Any] | None = None, depth: int = 8,
              name: str = "peopletex-stage") -> Iterator:
    """``fn(item)`` for each item (the item itself without ``fn``), computed on a thread.

    The thread runs up to ``depth`` results ahead of the consumer. An error on
    the thread is raised here, in order, after the results before it. When the
    consumer stops early the thread is told to stop and is waited for, and the
    thread closes ``items`` (a chain of stages shuts down stage by stage).
    """
    q: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    done = object()

    def put(item) -> bool:
        while not stop.is_set():
            try:
                q.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def work():
        it = iter(items)
        try:
            for item in it:
                if stop.is_set() or not put(item if fn is None else fn(item)):
                    return
            put(done)
        except BaseException as exc:  # handed to the consumer, raised there
            put(_Failure(exc))
        finally:
            _close(it)  # an earlier stage stops and joins its own thread now, not when collected

    thread = threading.Thread(target=work, name=name, daemon=True)
    thread.start()
    try:
        while True:
            item = q.get()
            if item is done:
                return
            if isinstance(item, _Failure):
                raise item.exc
            yield item
    finally:
        stop.set()
        thread.join()


def run_pool(items: Iterable, make_fn: Callable[[], Callable[[Any], Any]], workers: int = 2,
             depth: int = 8, name: str = "peopletex-pool") -> Iterator:
    """``fn(item)`` for each item, in order, computed by ``workers`` threads at once.

    Each worker calls ``make_fn()`` once for its own ``fn`` (an OpenCV
    network is not shared between threads), so the work must not depend on
    the order of items. Up to ``depth`` items are in flight; an error is
    raised here, in order.
    """
    from concurrent.futures import ThreadPoolExecutor

    local = threading.local()

    def call(item):
        fn = getattr(local, "fn", None)
        if fn is None:
            fn = local.fn = make_fn()
        return fn(item)

    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix=name)
    pending: "queue.SimpleQueue" = queue.SimpleQueue()
    in_flight = 0
    it = iter(items)
    try:
        for item in it:
            pending.put(pool.submit(call, item))
            in_flight += 1
            if in_flight >= depth:
                yield pending.get().result()
                in_flight -= 1
        while in_flight:
            yield pending.get().result()
            in_flight -= 1
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _close(it)
