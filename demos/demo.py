"""The demo asset: the built-in sample footage, baked once and kept in the cache, for ``peopletex demo``.

On the first run the demo makes the project's own sample footage
(:mod:`peopletex.sample_footage`: a drawn figure repeating wave, squat,
kick and jump on a green screen), writes it as an mp4, bakes it with
:func:`peopletex.bake` and keeps the asset in the user cache folder
(``$XDG_CACHE_HOME/peopletex``, else ``~/.cache/peopletex``), named by a hash
of everything that decides its content: :data:`DEMO_VERSION`, the package and
asset-format versions, the footage settings, the bake options and a hash of
the generator's and the baker's source. Later runs load it from there. The asset appears in the cache only when complete (the
baker writes a temporary file beside it and renames it into place).

The baker names its motifs ``motif_0``, ``motif_1``, ... by significance
(section 2.2 of the paper). The demo knows the truth of its own footage, so
it names each motif after the action that fills most of its occurrences
(:func:`action_names`) and renames the baked asset's actions so, in place: the alphabet reads
``idle, wave, kick, ...`` and game code can say ``sprite.perform("kick")``.

The command itself (:mod:`peopletex.cli.demo`) opens the asset in the
window player, or renders a clip that performs every action (:func:`tour`)
where no window opens.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import sys
import tempfile
import time
import warnings
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import AssetError, PeopletexError

__all__ = [
    "BAKE_OPTIONS",
    "DEMO_VERSION",
    "DemoAsset",
    "SampleSpec",
    "WALKING_SAMPLE",
    "action_names",
    "cache_dir",
    "cache_key",
    "demo_asset",
    "tour",
]

DEMO_VERSION = 2
"""Bump when the demo's recipe (footage, bake, naming) changes, so caches are rebuilt."""

BAKE_OPTIONS = {"motifs": 4}
"""Options of the demo's bake: the four actions (the baker finds the rest pose itself, as ``rest``)."""

ACTION_FRACTION = 1 / 3
"""A motif is named after the action that fills the most of its frames, if at least this fraction."""

IDLE_FRACTION = 0.5
"""Otherwise it is named ``idle`` if the rest pose fills at least this fraction of its frames."""

DEFAULT_CLIP_SECONDS = 10.0
"""Length of the clip rendered when there is no window."""


class DemoError(PeopletexError):
    """The demo's cache folder or options are unusable."""


@dataclass(frozen=True)
class SampleSpec:
    """The demo footage: arguments of :func:`peopletex.sample_footage.generate`."""

    frames: int = 900
    size: tuple[int, int] = (320, 240)
    fps: float = 30.0
    seed: int = 0
    background: str = "green"
    script: str = "actions"  #: "actions": the shuffled built-in actions; "walking": walks back and forth

    @classmethod
    def parse(cls, text: str) -> SampleSpec:
        """``"300,96x72,15"`` (frames, WxH, fps) -> a spec (the demo's hidden ``--sample``)."""
        m = re.fullmatch(r"\s*(\d+)\s*,\s*(\d+)x(\d+)\s*,\s*(\d+(?:\.\d*)?|\.\d+)\s*", text or "")
        if not m:
            raise DemoError(f"--sample {text!r} is not FRAMES,WxH,FPS, e.g. 300,96x72,15")
        return cls(int(m.group(1)), (int(m.group(2)), int(m.group(3))), float(m.group(4)))

    def describe(self) -> str:
        if self.script == "walking":
            return f"walks with squats and kicks, {self.size[0]}x{self.size[1]} at {self.fps:g} fps"
        return f"{self.frames} frames, {self.size[0]}x{self.size[1]} at {self.fps:g} fps"

    def footage(self):
        """Make the footage (:func:`~peopletex.sample_footage.generate`)."""
        from peopletex.sample_footage import generate, walking_script

        if self.script == "walking":
            return generate(script=walking_script(seed=self.seed, fps=self.fps), size=self.size, fps=self.fps,
                            seed=self.seed, background=self.background, drift=0.2)
        if self.script != "actions":
            raise DemoError(f"sample script {self.script!r} is not 'actions' or 'walking'")
        return generate(n_frames=self.frames, size=self.size, fps=self.fps, seed=self.seed,
                        background=self.background)


WALKING_SAMPLE = SampleSpec(script="walking")
"""The walking sample (``game_loop --walk``): a figure walking right and left across the frame
(:func:`~peopletex.sample_footage.walking_script`, about 38 s), a squat or a kick at
each end; ``frames`` does not apply to it."""


@dataclass
class DemoAsset:
    """Where the demo asset is and how it was got."""

    path: Path
    cached: bool                  #: True: loaded from the cache; False: baked now
    seconds: float                #: time spent making (or finding) it
    names: dict[str, int] = field(default_factory=dict)   #: action name -> motif id (baked now only)


def cache_dir() -> Path:
    """The user cache folder: ``$XDG_CACHE_HOME/peopletex``, else ``~/.cache/peopletex``."""
    base = os.environ.get("XDG_CACHE_HOME")
    root = Path(base) if base and os.path.isabs(base) else Path.home() / ".cache"
    return root / "peopletex"


def code_fingerprint() -> str:
    """A hash of the source of the footage generator, the baker and the asset format.

    Part of the cache key, so that an editable install whose baker has changed
    bakes the demo again instead of playing an asset its old code made.
    """
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    files = [*sorted((root / "sample_footage").glob("*.py")), *sorted((root / "asset_format").glob("*.py")),
             *sorted((root / "bake").glob("*.py")), *sorted((root / "bake" / "report").glob("*.py"))]
    for f in files:
        try:
            h.update(f.name.encode() + b"\0" + f.read_bytes())
        except OSError:  # an installed copy without some file: the version numbers still key it
            h.update(f.name.encode() + b"\0missing")
    return h.hexdigest()[:16]


def cache_key(spec: SampleSpec) -> str:
    """A short hash of everything that decides the demo asset's content.

    The recipe: :data:`DEMO_VERSION`, the package and asset-format versions,
    the footage settings, :data:`BAKE_OPTIONS` and :func:`code_fingerprint`.
    """
    from .. import __version__
    from ..asset_format import FORMAT_VERSION

    recipe = {"demo": DEMO_VERSION, "peopletex": __version__, "format": FORMAT_VERSION,
              "sample": asdict(spec), "bake": BAKE_OPTIONS, "code": code_fingerprint()}
    return hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()[:16]


def action_names(asset, footage) -> dict[str, int]:
    """Name the asset's motifs after the true actions of ``footage``.

    A motif's occurrences cover source frames that the footage labels with an
    action or with ``"idle"`` (the rest pose). The baker's motifs start a little
    before an action and end a little after it, so rest frames are discounted:
    a motif is named after the action that labels most of its frames if that
    is at least :data:`ACTION_FRACTION` of them, else ``idle`` if the rest pose
    fills at least :data:`IDLE_FRACTION` (unless the baker found the rest pose
    itself and named it ``rest``). Where two motifs would get one name,
    the better-matched keeps it; motifs left unnamed keep the baker's ``motif_K``.

    Returns
    -------
    dict
        Action name -> motif id, as :func:`peopletex.bake` takes it (``names=``).
    """
    from peopletex.sample_footage import IDLE

    from ..bake.pipeline import REST_NAME

    start = int(asset.source_start)
    best: dict[str, tuple[float, int]] = {}
    rest = {asset.action(n).motif for n in asset.actions if n == REST_NAME}  # the baker named it already
    for motif in asset.motifs:
        if motif.id in rest:
            continue
        labels = Counter(footage.action_at(start + i) for s, e in motif.occurrences for i in range(s, e))
        total = sum(labels.values())
        if not total:
            continue
        acts = [(n, c / total) for n, c in labels.most_common() if n != IDLE]
        if acts and acts[0][1] >= ACTION_FRACTION:
            name, share = acts[0]
        elif labels[IDLE] / total >= IDLE_FRACTION:
            name, share = IDLE, labels[IDLE] / total
        else:
            continue
        if name not in best or share > best[name][0]:
            best[name] = (share, motif.id)
    return {name: mid for name, (_, mid) in best.items()}


def _usable(path: Path) -> bool:
    from ..asset_format import load

    try:
        with load(path) as asset:
            return asset.frame_count > 0 and bool(asset.actions)
    except AssetError:
        return False


def demo_asset(spec: SampleSpec = SampleSpec(), *, cache: str | os.PathLike | None = None,
               log=None) -> DemoAsset:
    """The baked demo asset: from the cache, or made and baked now.

    Parameters
    ----------
    spec : SampleSpec
        The footage to make (the default is the demo's).
    cache : path, optional
        The cache folder; default :func:`cache_dir`.
    log : callable, optional
        Given a line of text for each step (default: print to stderr).

    Raises
    ------
    DemoError
        The cache folder cannot be made or written.
    BakeError
        The bake failed (a bug in the demo's recipe, since the footage is known).
    """
    from ..asset_format import load
    from ..asset_format.rename import rename_actions
    from ..bake.pipeline import BakeWarning, bake
    from peopletex.sample_footage import write_video

    log = log or (lambda line: print(line, file=sys.stderr))
    t0 = time.perf_counter()
    folder = Path(cache) if cache is not None else cache_dir()
    target = folder / f"demo-{cache_key(spec)}.ptex"
    if target.is_file():
        if _usable(target):
            return DemoAsset(target, True, time.perf_counter() - t0)
        log(f"the cached demo asset {target} is unreadable; baking it again")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix="demo-work-", dir=folder))
    except OSError as exc:
        raise DemoError(f"cannot write the demo cache folder {folder} ({exc.strerror}); "
                        "set XDG_CACHE_HOME to a writable folder") from None
    try:
        log(f"making the sample footage ({spec.describe()}) and baking it; later runs use the cache")
        footage = spec.footage()
        video = write_video(footage, work / "sample.mp4")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BakeWarning)  # fewer motifs in tiny test clips is fine
            first = bake(video, work / "motifs.ptex", **BAKE_OPTIONS)
        with load(first.path) as found:
            names = action_names(found, footage)
            by_motif = {found.action(a).motif: a for a in found.actions}
        renames = {by_motif[k]: name for name, k in names.items() if by_motif[k] != name}
        if renames:  # the actions named after the footage's truth, in place: the frames and joins as baked
            rename_actions(first.path, renames)
        os.replace(first.path, target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return DemoAsset(target, False, time.perf_counter() - t0, names)


def tour(actions) -> list[str]:
    """The actions a demo clip performs: every one but the rest pose (the sample's idle
    and the baker's rest), in the order given; all of them if that leaves none."""
    from peopletex.sample_footage import IDLE

    from ..bake.pipeline import REST_NAME

    return [a for a in actions if a not in (IDLE, REST_NAME)] or list(actions)
