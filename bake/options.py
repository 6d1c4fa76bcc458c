"""Every bake setting and its default, in one place (documented in docs/baking.md).

The command line reads its defaults from :class:`BakeOptions`, so this module
imports the baker's modules only when :meth:`BakeOptions.check` runs.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from ..errors import BakeError

METHODS = ("auto", "exact", "stochastic")


@dataclass
class BakeOptions:
    motif_length: int | str | None = None  # window frames; None: whole spans where a rest pose recurs, else 4/3 s
    motifs: int | str = 4  # K, the actions asked for (the rest pose not counted); "auto": every repeated one
    range: float | None = None  # R in standardized signal units; None: derived from the data
    method: str = "auto"  # exact up to 20,000 windows, stochastic beyond (docs/baking.md, "Long footage")
    signal: str = "multi"  # measured best on the evaluation set (docs/baking.md, "Finding the actions")
    segment: str = "auto"
    background: str | None = None  # clean plate image, for --segment plate
    color: str = "purple"  # colour range for --segment color
    person: str | None = None  # who to bake with several people in view; None: the largest
    closer_legs: bool = True  # the learned matte's second look at the legs and feet (docs/baking.md, "The feet")
    pose: bool = False  # also bake the 2-D skeleton (33 landmarks) of every frame
    matte: str | None = None  # matte video or images, for --segment alpha
    start: int = 0
    end: int | None = None
    roi: str | None = None  # "x,y,w,h"
    fps: float | None = None  # frame rate of an image sequence
    names: dict[str, int] = field(default_factory=dict)  # action name -> motif index
    seed: int = 0
    encoding: str | None = None  # frame encoding; None: the format's default
    pad: int = 4  # pixels of margin around the person's bbox in each crop
    line_threshold: float = 0.03  # edge movement (fraction of person height) still "fixed"
    exit_window: int | None = None  # frames searched around occurrence ends/starts; None: m/4
    join_overlap: float = 0.65  # the least overlap of two frames at their feet that may be joined (join_gate)
    join_floor: float = 0.6  # the least full-resolution overlap of a kept join's two frames at their feet (docs/joins.md)
    join_flow: bool = True  # bake an optical flow for every pair a morph step shows (join_flow, docs/joins.md)
    report: str | None = None  # folder for the picture report
    progress: bool = False
    workers: int | None = None  # processes for the per-frame pass; None: every core. Not in the asset

    def check(self) -> None:
        from ..asset_format import MAX_FPS, MIN_FPS
        from .features import SIGNALS
        from .person_matte import parse_person
        from .segment import MODES

        if self.signal == "pose":
            self.pose = True  # the pose signal is made from the skeleton
        if self.method not in METHODS:
            raise BakeError(f"--method {self.method!r} is not one of {', '.join(METHODS)}")
        if self.signal not in SIGNALS:
            raise BakeError(f"--signal {self.signal!r} is not one of {', '.join(SIGNALS)}")
        if self.segment not in MODES:
            raise BakeError(f"--segment {self.segment!r} is not one of {', '.join(MODES)}")
        if self.motifs != "auto" and (not isinstance(self.motifs, int) or isinstance(self.motifs, bool)
                                      or self.motifs < 1):
            raise BakeError(f"--motifs {self.motifs!r} must be 'auto' or a whole number of at least 1")
        if self.motif_length == "auto":
            pass
        elif self.motif_length is not None and (not isinstance(self.motif_length, int) or self.motif_length < 4):
            raise BakeError(f"--motif-length {self.motif_length!r} must be 'auto' or at least 4 frames")
        if self.range is not None and not (isinstance(self.range, (int, float)) and 0 < self.range < math.inf):
            raise BakeError(f"--range {self.range} must be a positive, finite number")
        if self.fps is not None and not (isinstance(self.fps, (int, float)) and MIN_FPS <= self.fps <= MAX_FPS):
            raise BakeError(f"--fps {self.fps} must be a frame rate from {MIN_FPS:g} to {MAX_FPS:g}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise BakeError(f"--seed {self.seed!r} must be a whole number, 0 or more")
        if self.start < 0:
            raise BakeError(f"--start {self.start} must be 0 or more")
        if self.end is not None and self.end <= self.start:
            raise BakeError(f"--end {self.end} must be after --start {self.start}")
        if self.person is not None:
            parse_person(self.person)
        if self.workers is not None and (not isinstance(self.workers, int) or isinstance(self.workers, bool)
                                         or self.workers < 1):
            raise BakeError(f"--workers {self.workers!r} must be a whole number of at least 1")
        if self.pad < 0:
            raise BakeError(f"--pad {self.pad} must be 0 or more")
        if not isinstance(self.closer_legs, bool):
            raise BakeError(f"closer_legs must be True or False, got {self.closer_legs!r}")
        if not isinstance(self.join_flow, bool):
            raise BakeError(f"join_flow must be True or False, got {self.join_flow!r}")
        if (not isinstance(self.join_overlap, (int, float)) or isinstance(self.join_overlap, bool)
                or not 0.0 <= self.join_overlap < 1.0):
            raise BakeError(f"--join-overlap {self.join_overlap!r} must be a number from 0 (no gate) to below 1")
        if (not isinstance(self.join_floor, (int, float)) or isinstance(self.join_floor, bool)
                or not 0.0 <= self.join_floor < 1.0):
            raise BakeError(f"--join-floor {self.join_floor!r} must be a number from 0 (no check) to below 1")
        for name, k in self.names.items():
            if not name or any(c.isspace() for c in name):
                raise BakeError(f"action name {name!r} must be non-empty with no spaces")
            if not isinstance(k, int) or k < 0:
                raise BakeError(f"--name {name}={k}: the motif index must be 0 or more")
        if len(set(self.names.values())) != len(self.names):
            raise BakeError("--name gives two names to one motif")

    def settings(self) -> dict:
        """The settings recorded in the asset for reproducibility."""
        d = asdict(self)
        for k in ("report", "progress", "workers"):  # how it was run, not what it made
            d.pop(k)
        d["names"] = dict(self.names)
        return {k: v for k, v in d.items() if v is not None}


def parse_names(items: list[str]) -> dict[str, int]:
    """``["high_kick=2", ...]`` -> {"high_kick": 2}."""
    out = {}
    for item in items or []:
        name, sep, k = item.partition("=")
        if not sep:
            raise BakeError(f"--name {item!r} is not NAME=MOTIF (for example high_kick=2)")
        if name in out:
            raise BakeError(f"--name {name} is given twice")
        try:
            out[name] = int(k)
        except ValueError:
            raise BakeError(f"--name {item!r}: the motif index {k!r} is not a whole number") from None
    return out
