"""``peopletex rename``: the command line over :func:`peopletex.asset_format.rename.rename_actions`."""

from __future__ import annotations

import argparse

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """``peopletex rename ASSET OLD=NEW ...``: rename actions in the asset file, in place."""
    from ..asset_format.rename import parse_renames, rename_actions

    renames = parse_renames(args.renames)
    names = rename_actions(args.asset, renames)
    if not args.quiet:
        print(f"renamed {len(renames)} action(s) in {args.asset}; its actions are now {', '.join(names)}")
    return 0
