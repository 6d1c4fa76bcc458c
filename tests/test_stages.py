"""Work beside the bake's main thread (bake/stages.py ``Beside``)."""

from __future__ import annotations

import threading
import time

import pytest

from peopletex.bake.stages import Beside
from peopletex.errors import BakeError


def test_the_work_runs_on_its_own_thread_while_the_block_goes_on():
    started, main = threading.Event(), threading.get_ident()
    seen = []

    def work():
        started.set()
        seen.append(threading.get_ident())
        return 42

    with Beside(work) as beside:
        assert started.wait(5)
        assert beside.result() == 42
    assert seen and seen[0] != main


def test_its_error_is_raised_by_result():
    def work():
        raise BakeError("refused")

    with pytest.raises(BakeError, match="refused"):
        with Beside(work) as beside:
            beside.result()


def test_where_the_block_fails_the_works_refusal_is_the_error_given():
    def work():
        time.sleep(0.05)  # still running when the block fails: waited for on the way out
        raise BakeError("the matte is not a person")

    with pytest.raises(BakeError, match="not a person") as info:
        with Beside(work):
            raise BakeError("no repeated action was found")
    assert info.value.__suppress_context__


def test_where_the_block_fails_and_the_work_succeeds_the_blocks_error_stands():
    done = []
    with pytest.raises(ValueError, match="block"):
        with Beside(lambda: done.append(1)):
            raise ValueError("block")
    assert done == [1]  # waited for


def test_an_interrupt_is_not_replaced():
    def work():
        raise BakeError("refused")

    with pytest.raises(KeyboardInterrupt):
        with Beside(work):
            raise KeyboardInterrupt
