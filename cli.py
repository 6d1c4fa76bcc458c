"""The ``peopletex`` command line: bake, inspect, render, play, demo.

Every error caused by bad input is printed as one line on stderr and exits
with status 2; ``--debug`` shows the traceback as well.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Callable, Sequence

from .errors import NotBuiltError, PeopletexError

EXIT_OK = 0
EXIT_USAGE = 2


def _not_built(command: str, issue: str) -> Callable[[argparse.Namespace], int]:
    def run(args: argparse.Namespace) -> int:
        raise NotBuiltError(
            f"'peopletex {command}' is not built yet in this version ({issue}); "
            "nothing was done"
        )

    return run


def _command(module: str, function: str) -> Callable[[argparse.Namespace], int]:
    """Import the implementing module only when its subcommand runs."""

    def run(args: argparse.Namespace) -> int:
        import importlib

        return getattr(importlib.import_module(module), function)(args)

    return run


def _add_bake(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bake",
        help="turn footage of a person into an asset file",
        description="Segment the person, find the repeated actions (motifs), "
        "build transitions and morph lines, and write one .ptex asset.",
    )
    p.add_argument("footage", help="a video file, a folder or glob of images, or RGBA PNGs")
    p.add_argument("-o", "--output", required=True, help="the asset file to write (.ptex)")
    p.set_defaults(run=_not_built("bake", "the baker"))


def _add_inspect(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "inspect",
        help="print what an asset holds",
        description="Print an asset's alphabet, occurrences and transitions.",
    )
    p.add_argument("asset", help="a .ptex asset file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(run=_command("peopletex.inspect", "run"))


def _add_render(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "render",
        help="render a sprite headless to a video or PNG sequence",
        description="Render an asset's sprite offscreen (EGL) to a video or an RGBA PNG sequence.",
    )
    p.add_argument("asset", help="a .ptex asset file")
    p.add_argument("-o", "--output", required=True, help="out.mp4, or DIR/%%05d.png")
    p.set_defaults(run=_not_built("render", "the renderer"))


def _add_play(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play",
        help="play a sprite in a window and drive it from the keyboard",
        description="Open a window; number keys perform actions, R toggles random mode, "
        "space pauses, Esc quits.",
    )
    p.add_argument("asset", help="a .ptex asset file")
    p.set_defaults(run=_not_built("play", "the window"))


def _add_demo(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="bake the built-in sample footage and play it",
        description="Make the sample footage, bake it (cached after the first run) and show it.",
    )
    p.set_defaults(run=_not_built("demo", "the demo"))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="peopletex",
        description="Controllable photoreal sprites from live-action footage of a person.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"peopletex {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add in (_add_bake, _add_inspect, _add_render, _add_play, _add_demo):
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or EXIT_OK)
    except PeopletexError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"peopletex {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"peopletex {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
