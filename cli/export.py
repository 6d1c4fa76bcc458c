"""``peopletex export``: the command line over :func:`peopletex.export.export_sprite`."""

from __future__ import annotations

import argparse

from ..export.atlas import ExportError

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """``peopletex export ASSET -o DIR``: write the atlas, sprite.json, sprite.tres and the web player."""
    from ..asset_format import load
    from ..export import export_sprite

    actions = None
    if args.actions is not None:
        actions = [a.strip() for a in args.actions.split(",")]
        if any(not a for a in actions):
            raise ExportError(f"--actions {args.actions!r} must be action names separated by commas, e.g. wave,kick")
    with load(args.asset) as asset:
        result = export_sprite(asset, args.output, scale=args.scale, actions=actions, max_page=args.max_page,
                               fmt=args.format)
    if not args.quiet:
        print(result.summary())
    return 0
