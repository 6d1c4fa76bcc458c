"""The ``peopletex`` command line: bake, inspect, render, play, demo, export, rename.

This module holds the parser and :func:`main`; each subcommand's ``run(args)``,
which turns the parsed options into plain values and calls the library, is in
a module of its own here (:mod:`~peopletex.cli.render`, :mod:`~peopletex.cli.play`,
...), imported only when that subcommand runs, and :mod:`~peopletex.cli.values`
reads the option values they share (sizes, action lists, backgrounds).

Every error caused by bad input is printed as one line on stderr and exits
with status 2; ``--debug`` shows the traceback as well.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence

from ..errors import PeopletexError
from ..runtime.defaults import DEFAULT_SECONDS, DEFAULT_SEED

EXIT_OK = 0
EXIT_USAGE = 2


def _command(module: str, function: str) -> Callable[[argparse.Namespace], int]:
    """Import the implementing module only when its subcommand runs."""

    def run(args: argparse.Namespace) -> int:
        import importlib

        return getattr(importlib.import_module(module), function)(args)

    return run


class _Subcommand(argparse.ArgumentParser):
    """A subcommand's parser whose options may be added the first time it is used.

    ``fill(parser)``, where given, adds the options when the parser first parses or prints its
    help or usage: the bake options' choices and the numbers in their help are read from the
    baker's own modules, and only ``peopletex bake`` pays for importing those.
    """

    def __init__(self, *args, fill: Callable[[argparse.ArgumentParser], None] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self._fill = fill

    def filled(self) -> _Subcommand:
        """This parser with its options added (they are added once)."""
        if self._fill is not None:
            fill, self._fill = self._fill, None
            fill(self)
        return self

    def parse_known_args(self, args=None, namespace=None):
        self.filled()
        return super().parse_known_args(args, namespace)

    def format_help(self) -> str:
        self.filled()
        return super().format_help()

    def format_usage(self) -> str:
        self.filled()
        return super().format_usage()


def _seconds(value: float) -> str:
    """A length in seconds as the help texts write it: a fraction with a small denominator
    (``4/3``) or a plain number."""
    from fractions import Fraction

    f = Fraction(value).limit_denominator(12)
    return str(f.numerator) if f.denominator == 1 else f"{f.numerator}/{f.denominator}"


def _int_or_auto(what: str):
    """An argparse type: a whole number or the word 'auto' (``what`` names the number in errors)."""

    def parse(text: str) -> int | str:
        if text == "auto":
            return text
        try:
            return int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what} or 'auto'") from None

    return parse


def _add_bake(sub: argparse._SubParsersAction) -> None:
    sub.add_parser(
        "bake",
        help="turn footage of a person into an asset file",
        description="Segment the person, find the repeated actions (motifs), "
        "build transitions and morph lines, and write one .ptex asset.",
        fill=_bake_options,
    )


def _bake_motif_options(g, d) -> None:
    """The bake options that steer motif discovery, into argument group ``g`` (``d``: the defaults)."""
    from ..bake import discovery, pipeline
    from ..bake.features import SIGNALS
    from ..bake.options import METHODS

    window = discovery.DEFAULT_SECONDS
    exact = discovery.EXACT_MAX_WINDOWS
    g.add_argument("--motif-length", type=_int_or_auto("a number of frames"), default=d.motif_length,
                   metavar="N",
                   help="search window in frames, or 'auto'. Default: where the actor keeps coming back "
                   "to a rest pose, each action is taken whole from one rest to the next; otherwise "
                   f"windows of {_seconds(window)} s ({max(4, round(30 * window))} frames at 30 fps); auto "
                   f"tries {_seconds(min(discovery.AUTO_LENGTHS))} to {_seconds(max(discovery.AUTO_LENGTHS))} s "
                   "there and keeps the one whose motifs cover the footage best")
    g.add_argument("--motifs", type=_int_or_auto("a whole number"), default=d.motifs, metavar="K",
                   help=f"how many actions to find, the rest pose not counted (default {d.motifs}), or 'auto': "
                   "every action that is repeated")
    g.add_argument("--range", type=float, default=d.range, metavar="R",
                   help="match range in standardized signal units (default from the data: "
                   f"{discovery.SPAN_RANGE_FACTOR:g}x the median nearest-neighbour distance between whole "
                   f"actions, at most {discovery.SPAN_MAX_RANGE:g}, where a rest pose "
                   "recurs; twice that between windows otherwise)")
    g.add_argument("--method", choices=METHODS, default=d.method,
                   help="the window search: exhaustive, SAX + random projection (checked against the "
                   f"exhaustive one), or auto: exhaustive up to {exact:,} windows (about "
                   f"{exact / 30 / 60:.0f} minutes at 30 fps), SAX beyond (default {d.method})")
    g.add_argument("--signal", choices=SIGNALS, default=d.signal,
                   help="what drives the search: the bbox aspect ratio alone (the paper's), several "
                   "standardized features (aspect, box height and width, centroid height, area), the "
                   "skeleton's joints (implies --pose), or auto: the skeleton where --pose found one in "
                   f"{pipeline.AUTO_POSE_SHARE * 100:g}%% of frames, else multi (default {d.signal})")
    g.add_argument("--name", action="append", default=[], metavar="NAME=K",
                   help="name motif K (0 = most significant) NAME; repeatable")
    g.add_argument("--seed", type=int, default=d.seed, help=f"seed of the stochastic search (default {d.seed})")


def _bake_options(p: argparse.ArgumentParser) -> None:
    """The bake parser's options: every default, choice list and number in a help text is read
    from the baker's definitions (bake/options.py, and the modules whose constants they are)."""
    from ..bake.footage import DEFAULT_FPS
    from ..bake.options import BakeOptions
    from ..bake.segment import MODES

    d = BakeOptions()  # every default below is read from here
    p.add_argument("footage", nargs="+",
                   help="a video file, a folder or glob of images, or RGBA PNGs; several clips bake one "
                   "after another into the folder -o names")
    p.add_argument("-o", "--output", required=True,
                   help="the asset file to write (.ptex); with several clips, or given a folder, the "
                   "folder to write NAME.ptex into for each clip NAME")
    _bake_motif_options(p.add_argument_group("actions (motif discovery)"), d)
    g = p.add_argument_group("joins")
    g.add_argument("--join-overlap", type=float, default=d.join_overlap, metavar="IOU",
                   help="the least overlap of two frames' people, placed at their feet, that a join may "
                   f"connect (default {d.join_overlap:g}; 0 joins any pair, as the paper does). Where it "
                   "leaves an action unreachable, the bake says which")
    g.add_argument("--join-floor", type=float, default=d.join_floor, metavar="IOU",
                   help="the least overlap of a kept join's two frames at their feet, checked again on the "
                   f"frames as the asset stores them (default {d.join_floor:g}; 0: no check). A join under "
                   "it is dropped and the graph pruned again")
    g.add_argument("--no-join-flow", dest="join_flow", action="store_false", default=d.join_flow,
                   help="bake no optical flow for the morph steps (smaller asset, faster bake): every morph "
                   "is then drawn along its feature lines (docs/joins.md)")
    g = p.add_argument_group("input and segmentation")
    g.add_argument("--closer-legs", action=argparse.BooleanOptionalAction, default=d.closer_legs,
                   help="whether the learned person matte looks at the legs and feet a second time, on a "
                   "crop around them, to keep the shoes the first look drops (default: "
                   f"{'on' if d.closer_legs else 'off'}; --no-closer-legs bakes faster on walking footage: "
                   "docs/baking.md, \"The feet\")")
    g.add_argument("--segment", default=d.segment,
                   choices=MODES,
                   help=f"how to separate the person from the background (default {d.segment}: a supplied "
                   "matte or plate, a green or blue screen, a plate estimated from the clip where it "
                   "agrees with the learned person matte, otherwise the learned person matte)")
    g.add_argument("--person", default=d.person, metavar="WHO",
                   help="with several people in view, the one to bake: largest (default), left, right, "
                   "centre, or X,Y (a point on them in the first frame they appear in)")
    g.add_argument("--pose", action="store_true", default=d.pose,
                   help="also bake the person's 2-D skeleton in every frame (BlazePose's 33 landmarks)")
    g.add_argument("--background", default=d.background, metavar="IMG",
                   help="clean plate image, for --segment plate")
    g.add_argument("--color", default=d.color, metavar="RANGE",
                   help="for --segment color: a preset (purple, red, green, blue, yellow) or "
                   "'h,s,v:h,s,v' in OpenCV HSV")
    g.add_argument("--matte", default=d.matte, metavar="PATH", help="matte video or images, for --segment alpha")
    g.add_argument("--start", type=int, default=d.start, help=f"first source frame (default {d.start})")
    g.add_argument("--end", type=int, default=d.end, help="source frame to stop before (default: the end)")
    g.add_argument("--roi", default=d.roi, metavar="X,Y,W,H", help="bake only this region of the frame")
    g.add_argument("--fps", type=float, default=d.fps, help=f"frame rate of an image sequence (default {DEFAULT_FPS:g})")
    g = p.add_argument_group("where the work runs (the asset is the same byte for byte whichever)")
    g.add_argument("--workers", type=int, default=d.workers, metavar="N",
                   help="processes for the per-frame pass (default: every core; 1: all in this process)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the per-frame pass on the Dask cluster whose scheduler is at ADDRESS "
                   "(tcp://host:8786; needs peopletex[cluster]); its workers must reach the footage "
                   "at the same path")
    g = p.add_argument_group("output")
    g.add_argument("--encoding", default=d.encoding,
                   help="frame encoding in the asset (default: the format's default)")
    g.add_argument("--report", default=d.report, metavar="DIR",
                   help="write a picture report (index.html) into DIR")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")
    p.set_defaults(run=_command("peopletex.cli.bake", "run"))


def _add_inspect(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "inspect",
        help="print what an asset holds",
        description="Print an asset's alphabet, occurrences and transitions.",
    )
    p.add_argument("asset", help="a .ptex asset file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(run=_command("peopletex.cli.inspect", "run"))


def _add_render(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "render",
        help="render a sprite headless to a video or PNG sequence",
        description="Render an asset's sprite offscreen (EGL) to a video or an RGBA PNG sequence, "
        "performing the actions given, one after another.",
    )
    p.add_argument("asset", help="a .ptex asset file")
    p.add_argument("-o", "--output", required=True,
                   help="out.mp4 (also .m4v, .mov; .avi as MJPG), or DIR/%%05d.png for RGBA PNGs")
    p.add_argument("--perform", metavar="A,B,...",
                   help="actions to perform one after another, e.g. kick,wave (see peopletex inspect)")
    p.add_argument("--seconds", type=float, metavar="S",
                   help=f"length (default: until the actions have played, or {DEFAULT_SECONDS:g} s)")
    p.add_argument("--size", metavar="WxH", help="output size in pixels (default: the footage's)")
    p.add_argument("--background", metavar="IMG",
                   help="an image stretched behind the sprite, or a colour #rrggbb or r,g,b "
                   "(default: dark grey for video, transparent for PNGs)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED,
                   help=f"the sprite's random seed (default {DEFAULT_SEED})")
    p.add_argument("--fps", type=float, help="output frame rate (default: the asset's)")
    p.add_argument("--random", action="store_true", help="random mode: between actions, take forks at random")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")
    p.set_defaults(run=_command("peopletex.cli.render", "run"))


def _add_play(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play",
        help="play a sprite in a window and drive it from the keyboard",
        description="Open a window; number keys 1-9 perform the asset's actions, R toggles random "
        "mode, space pauses, Esc quits. The window title shows the action and state.",
    )
    p.add_argument("asset", help="a .ptex asset file")
    p.add_argument("--random", action="store_true", help="start in random mode")
    p.add_argument("--walk", action="store_true",
                   help="click to walk the character there by its own root motion (the asset needs an "
                   "action that travels)")
    _add_window_options(p)
    p.set_defaults(run=_command("peopletex.cli.play", "run"))


def _add_window_options(p: argparse.ArgumentParser) -> None:
    """Options that `play` and `demo` share: the window and its test hooks."""
    p.add_argument("--size", metavar="WxH", help="window size in pixels (default: the footage's, scaled to fit)")
    p.add_argument("--background", metavar="IMG", help="an image stretched behind the sprite, or #rrggbb")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED,
                   help=f"the sprite's random seed (default {DEFAULT_SEED})")
    # Hooks for tests and scripted screenshots: quit after N frames stepped at a
    # fixed 1/fps, press keys at given frames, save the last frame.
    p.add_argument("--frames", type=int, help=argparse.SUPPRESS)
    p.add_argument("--keys", help=argparse.SUPPRESS)
    p.add_argument("--screenshot", help=argparse.SUPPRESS)


def _add_demo(sub: argparse._SubParsersAction) -> None:
    from ..demos.demo import DEFAULT_CLIP_SECONDS

    p = sub.add_parser(
        "demo",
        help="bake the built-in sample footage and play it",
        description="Make the sample footage, bake it (cached after the first run) and show it in a "
        "window; without a display, render a short clip to a file and print its path.",
    )
    p.add_argument("--output", "-o", metavar="PATH",
                   help="where the clip goes when there is no window (default: demo.mp4 in the cache folder)")
    p.add_argument("--no-window", action="store_true", help="render the clip to a file even with a display")
    p.add_argument("--seconds", type=float, metavar="S",
                   help=f"length of the clip (default {DEFAULT_CLIP_SECONDS:g}), or how long the window stays open "
                   "(default: until closed)")
    _add_window_options(p)
    # A smaller sample clip (tests): frames, WxH and fps of the generated footage.
    p.add_argument("--sample", metavar="FRAMES,WxH,FPS", help=argparse.SUPPRESS)
    p.set_defaults(run=_command("peopletex.cli.demo", "run"))


def _add_export(sub: argparse._SubParsersAction) -> None:
    from ..export.atlas import MAX_PAGE_DEFAULT

    p = sub.add_parser(
        "export",
        help="write an engine-neutral export: atlas pages, JSON, a Godot resource and a web player",
        description="Write the asset's frames as texture atlas pages with TexturePacker JSON (PixiJS, "
        "Phaser), sprite.json with everything the sprite plays by, sprite.tres (Godot 4) and a "
        "WebGL2 player (index.html) into a folder.",
    )
    p.add_argument("asset", help="a .ptex asset file")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="the folder to write (new, empty, or an earlier export, which is replaced)")
    p.add_argument("--scale", type=float, default=1.0,
                   help="atlas pixels per source pixel, above 0 and at most 4 (default 1: the crops as they are)")
    p.add_argument("--actions", metavar="A,B,...", help="export only these actions (default: all)")
    p.add_argument("--max-page", type=int, default=MAX_PAGE_DEFAULT, metavar="PX",
                   help=f"most pixels a side of an atlas page (default {MAX_PAGE_DEFAULT})")
    p.add_argument("--format", choices=("png", "webp"), default="png",
                   help="atlas page images: png or lossless webp (default png)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=_command("peopletex.cli.export", "run"))


def _add_rename(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "rename",
        help="rename an asset's actions in place, without baking again",
        description="Give the asset's actions new names (OLD=NEW, e.g. motif_0=wave), rewriting the "
        "file atomically: the frames are copied byte for byte, nothing else changes.",
    )
    p.add_argument("asset", help="a .ptex asset file (rewritten in place)")
    p.add_argument("renames", nargs="+", metavar="OLD=NEW", help="an action's name and its new name")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=_command("peopletex.cli.rename", "run"))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="peopletex",
        description="Controllable photoreal sprites from live-action footage of a person.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"peopletex {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Subcommand)
    sub.required = True
    for add in (_add_bake, _add_inspect, _add_render, _add_play, _add_demo, _add_export, _add_rename):
        add(sub)
    return parser


class _Terminated(Exception):
    """SIGTERM, raised in the main thread so that ``with`` blocks clean up (a bake's temporary files)."""


class _StopSignals:
    """Ctrl-C and SIGTERM for a command: the first raises (KeyboardInterrupt, :class:`_Terminated`)
    so that the command unwinds and cleans up; the next one, which finds it unwinding, is dropped
    (raised inside a finalizer it would only be printed, and it could cut the clean-up short); a
    third ends the process at once, as the signal's default action does."""

    def __init__(self) -> None:
        self.seen = 0
        self.before: dict[int, object] = {}

    def install(self) -> None:
        self.before[signal.SIGTERM] = signal.signal(signal.SIGTERM, self)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not where Ctrl-C is ignored
            self.before[signal.SIGINT] = signal.signal(signal.SIGINT, self)

    def restore(self) -> None:
        for sig, handler in self.before.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)

    def __call__(self, signum, frame):
        self.seen += 1
        if self.seen == 1:
            raise KeyboardInterrupt() if signum == signal.SIGINT else _Terminated()
        if self.seen == 2:
            return
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    stops = None
    if threading.current_thread() is threading.main_thread():
        stops = _StopSignals()
        stops.install()
    try:
        return int(args.run(args) or EXIT_OK)
    except _Terminated:
        print(f"peopletex {args.command}: terminated", file=sys.stderr)
        return 143
    except PeopletexError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"peopletex {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"peopletex {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return EXIT_OK
    finally:
        if stops is not None:
            stops.restore()
