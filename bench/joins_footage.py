"""Generated footage with varied motion, for judging joins: the TUNE and REPORT sets of bench/joins.py.

Footage found to show visible joins had more varied motion than the default
script's: a weightlifter who stands, bends double and lifts, a dancer who mixes
many actions and walks both ways in one take. Each clip here is one take of
that kind, built from a script:

- several actions in one take, each repeated at least three times, in a new
  order every round (never the same action twice in a row), each repetition
  varied in tempo and amplitude by up to 10 %;
- walks to image left and right between some of them (direction changes),
  and rests of varying length (short for the dancer, whose actions flow);
- 20 to 40 s at 30 fps, 640x360 or 480x360, over the three backgrounds.

The TUNE clips (the drawn person ``ada``) are the ones a join setting may be
chosen on; the REPORT clips (``ben``, other seeds, scripts and backgrounds)
are what it is judged on.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from peopletex.sample_footage import (
    ACTION_SECONDS,
    IDLE,
    MORE_ACTION_SECONDS,
    SampleFootage,
    generate,
    write_video,
)

FPS = 30.0

# Nominal lengths (seconds) of the actions that have none in the generator.
SECONDS = {**ACTION_SECONDS, **MORE_ACTION_SECONDS,
           "reach": 1.6, "punch": 2.0, "raise": 2.2, "march": 2.0, "side_bend": 2.4, "clap": 1.8}

WALK_SPEED = 0.15  # of the width a second, as walking_script walks


@dataclass(frozen=True)
class Clip:
    name: str
    split: str  # "tune" or "report"
    actions: tuple[str, ...]
    repeats: int
    seed: int
    background: str
    size: tuple[int, int]
    figure: str = "ada"
    rest: tuple[float, float] = (0.5, 1.2)  # seconds of a rest between items
    walk_every: int = 0  # a walk after every this many actions (0: none)
    span: float = 0.15  # walks end within this fraction of the width from the centre
    tempo: float = 1.0  # the actions' lengths as a share of their nominal ones

    def script(self) -> list[tuple[str, int, float, float]]:
        """The clip's script: ``(action, frames, amplitude, x)`` entries for ``generate``."""
        rng = np.random.default_rng([self.seed, 11])
        items: list[tuple[str, int, float, float]] = [(IDLE, int(FPS), 1.0, 0.0)]
        x, last, done = 0.0, None, 0
        for _ in range(self.repeats):
            order = [self.actions[i] for i in rng.permutation(len(self.actions))]
            if order[0] == last:
                order[0], order[-1] = order[-1], order[0]
            for a in order:
                frames = int(round(SECONDS[a] * self.tempo * FPS * rng.uniform(0.9, 1.1)))
                items.append((a, frames, float(rng.uniform(0.9, 1.1)), x))
                done += 1
                rest = int(round(rng.uniform(*self.rest) * FPS))
                if self.walk_every and done % self.walk_every == 0:
                    # Walk the other way from where it stands, to a new place on that side.
                    way = "walk_right" if x <= 0 else "walk_left"
                    to = float(rng.uniform(0.5, 1.0) * self.span) * (1 if way == "walk_right" else -1)
                    walk = int(round(abs(to - x) / WALK_SPEED * FPS * rng.uniform(0.9, 1.1)))
                    items.append((IDLE, max(3, rest // 2), 1.0, x))
                    items.append((way, max(12, walk), 1.0, to))
                    x = to
                items.append((IDLE, rest, 1.0, x))
            last = order[-1]
        return items

    def footage(self) -> SampleFootage:
        return generate(script=self.script(), size=self.size, fps=FPS, seed=self.seed,
                        background=self.background, figure=self.figure, drift=0.0)


CLIPS: tuple[Clip, ...] = (
    # TUNE: ada.
    Clip("t-lifter", "tune", ("bend", "raise", "reach", "squat"), 3, 101, "plain", (640, 360)),
    Clip("t-dancer", "tune", ("kick", "jump", "side_bend", "clap", "punch", "march"), 3, 102, "textured",
         (640, 360), rest=(0.1, 0.4), walk_every=3, tempo=0.8),
    Clip("t-mixed", "tune", ("wave", "squat", "bend", "kick", "jump"), 3, 103, "green", (640, 360),
         rest=(0.3, 0.7), walk_every=5),
    # REPORT: ben, other seeds, scripts and backgrounds.
    Clip("r-lifter", "report", ("bend", "punch", "squat", "reach"), 3, 201, "green", (480, 360),
         figure="ben", rest=(0.4, 1.0)),
    Clip("r-dancer", "report", ("march", "clap", "kick", "wave", "jump"), 3, 202, "plain", (480, 360),
         figure="ben", rest=(0.1, 0.4), walk_every=3, span=0.18, tempo=0.85),
    Clip("r-mixed", "report", ("bend", "jump", "raise", "side_bend"), 3, 203, "textured", (640, 360),
         figure="ben", rest=(0.3, 0.7), walk_every=4),
)


def clips(split: str) -> list[Clip]:
    return [c for c in CLIPS if c.split == split]


def video(clip: Clip, folder: Path) -> Path:
    """The clip as an mp4 in ``folder`` (written once; an existing file is kept)."""
    path = Path(folder) / f"{clip.name}.mp4"
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.stem + ".part.mp4")
        write_video(clip.footage(), tmp)
        tmp.replace(path)
    return path


def describe(clip: Clip) -> str:
    """One line: the clip's length and what its script holds."""
    script = clip.script()
    n = sum(f for _, f, *_ in script)
    counts: dict[str, int] = {}
    for a, *_ in script:
        if a != IDLE:
            counts[a] = counts.get(a, 0) + 1
    held = ", ".join(f"{a} x{k}" for a, k in counts.items())
    return (f"{clip.name} ({clip.split}, {clip.figure}, {clip.background}, {clip.size[0]}x{clip.size[1]}, "
            f"seed {clip.seed}): {n / FPS:.1f} s, {held}")


if __name__ == "__main__":
    for c in CLIPS:
        print(describe(c))
