"""The command line restates no default: an option left out is what the library chooses without it."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from peopletex.bake import options
from peopletex.bake.options import BakeOptions
from peopletex.cli import build_parser
from peopletex.cli.bake import bake_options
from peopletex.runtime import defaults
from peopletex.runtime.offline import render
from peopletex.runtime.window import Player


def test_a_bake_with_no_options_has_every_bake_default():
    args = build_parser().parse_args(["bake", "clip.mp4", "-o", "clip.ptex"])
    got, want = BakeOptions(**bake_options(args)), BakeOptions()
    for f in dataclasses.fields(BakeOptions):
        if f.name == "progress":  # on where stderr is a terminal, whatever the default
            continue
        assert getattr(got, f.name) == getattr(want, f.name), f.name


def test_a_changed_bake_default_changes_the_command_line(monkeypatch, capsys):
    @dataclasses.dataclass
    class Changed(BakeOptions):
        motifs: int | str = 7
        seed: int = 3
        segment: str = "chroma"

    monkeypatch.setattr(options, "BakeOptions", Changed)
    parser = build_parser()
    args = parser.parse_args(["bake", "clip.mp4", "-o", "clip.ptex"])
    assert (args.motifs, args.seed, args.segment) == (7, 3, "chroma")
    with pytest.raises(SystemExit):
        parser.parse_args(["bake", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for words in ("not counted (default 7)", "search (default 3)", "background (default chroma:"):
        assert words in text


def test_render_play_and_demo_read_the_runtime_defaults():
    parser = build_parser()
    for argv in (["render", "a.ptex", "-o", "o.mp4"], ["play", "a.ptex"], ["demo"]):
        assert parser.parse_args(argv).seed == defaults.DEFAULT_SEED
    assert inspect.signature(render).parameters["seed"].default == defaults.DEFAULT_SEED
    assert inspect.signature(Player).parameters["seed"].default == defaults.DEFAULT_SEED


def _bake_choices(parser, option: str) -> tuple:
    sub = next(a for a in parser._subparsers._group_actions if a.choices and "bake" in a.choices)
    return tuple(next(a for a in sub.choices["bake"].filled()._actions if option in a.option_strings).choices)


def test_the_bake_choices_are_the_bakers_own():
    from peopletex.bake.features import SIGNALS
    from peopletex.bake.segment import MODES

    parser = build_parser()
    assert set(_bake_choices(parser, "--method")) == set(options.METHODS)
    assert set(_bake_choices(parser, "--signal")) == set(SIGNALS)
    assert set(_bake_choices(parser, "--segment")) == set(MODES)


def test_the_bake_help_numbers_are_the_bakers_own(monkeypatch, capsys):
    """The numbers the bake options' help gives are read from the constants the baker uses."""
    from peopletex.bake import discovery, pipeline

    monkeypatch.setattr(discovery, "DEFAULT_SECONDS", 2.0)
    monkeypatch.setattr(discovery, "AUTO_LENGTHS", (0.5, 2.0, 7.0))
    monkeypatch.setattr(discovery, "SPAN_RANGE_FACTOR", 3.25)
    monkeypatch.setattr(discovery, "EXACT_MAX_WINDOWS", 9_000)
    monkeypatch.setattr(pipeline, "AUTO_POSE_SHARE", 0.8)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["bake", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for words in ("windows of 2 s (60 frames at 30 fps)", "auto tries 1/2 to 7 s", "3.25x the median",
                  "up to 9,000 windows (about 5 minutes at 30 fps)", "found one in 80% of frames"):
        assert words in text, words


def test_the_command_line_imports_the_baker_only_for_a_bake():
    import ast
    import subprocess
    import sys

    code = ("import sys; from peopletex.cli import build_parser; p = build_parser(); "
            "p.parse_args(sys.argv[1:]); "
            "print(sorted(m for m in sys.modules if m.startswith('peopletex.bake.')))")

    def baker_modules(*argv):
        out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True)
        return ast.literal_eval(out.stdout)

    assert baker_modules("inspect", "a.ptex") == []
    assert "peopletex.bake.discovery" in baker_modules("bake", "clip.mp4", "-o", "clip.ptex")


@pytest.mark.parametrize("default", [True, False])
def test_the_closer_look_at_the_legs_can_be_turned_either_way(monkeypatch, capsys, default):
    @dataclasses.dataclass
    class Changed(BakeOptions):
        closer_legs: bool = default

    monkeypatch.setattr(options, "BakeOptions", Changed)
    parser = build_parser()
    for argv, want in (([], default), (["--closer-legs"], True), (["--no-closer-legs"], False)):
        args = parser.parse_args(["bake", "clip.mp4", "-o", "clip.ptex", *argv])
        assert bake_options(args)["closer_legs"] is want, argv
    with pytest.raises(SystemExit):
        parser.parse_args(["bake", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default: {'on' if default else 'off'};" in text
