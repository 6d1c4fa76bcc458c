"""Tampered snapshots are refused with SpriteError or restore a sprite that plays on without error."""

from __future__ import annotations

import pytest

from asset_builders import tiny_asset
from snapshot_tampering import exercise, snapshots


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return tiny_asset(tmp_path_factory.mktemp("tamper"))


@pytest.mark.parametrize("seed", [0, 1])
def test_tampered_snapshots_are_refused_or_play(tiny, seed):
    counts = exercise(tiny, snapshots(tiny), cases=400, seed=seed)
    assert counts["refused"] > 0 and counts["restored"] > 0  # both kinds of case were reached
