"""The scorer of ``--segment person``: the learned person matte (:mod:`.person_matte`) as a mode.

:class:`PersonScorer` finds and mattes the person with the two networks on
threads of their own, counts the others in view for the bake's warnings,
and, with no plate, removes the background's colour from the soft edge
against the transparent pixels near it
(:func:`~.background_subtraction.local_background`).
"""

from __future__ import annotations

import copy

from .background_subtraction import decontaminate
from .matte import Scorer
from .person_matte import (OTHERS_WARN, Model, PersonFinder, PersonMatter, PersonStats, parse_person,
                           smooth_boxes)
from .stages import run_ahead


class PersonScorer(Scorer):
    """The learned person matte (:mod:`.person_matte`): no plate, no screen needed."""

    name = "person"
    description = ("learned person matte (MediaPipe selfie segmentation on the frame, then on a crop "
                   "around the person; guided-filter edge at source resolution)")

    def __init__(self, person: str | None = None, refine: str = "guided", steady: bool = True,
                 lower: bool = True, pockets: bool = True, lower_schedule: bool = True):
        self.choose = parse_person(person)
        self.refine, self.steady = refine, steady
        # the legs' closer look (on by default: BakeOptions.closer_legs) and whether it runs only where needed,
        # the pockets' cut (docs/baking.md, "The feet")
        self.lower, self.lower_schedule, self.pockets = lower, lower_schedule, pockets
        self.finder: PersonFinder | None = None
        self.matter: PersonMatter | None = None

    def prepare(self, footage=None):
        """Load the two networks (one per stage): a missing or corrupt model fails here, before any work."""
        self.finder = PersonFinder(Model(), self.choose)
        self.matter = PersonMatter(Model(), refine=self.refine, steady=self.steady, lower=self.lower,
                                   lower_schedule=self.lower_schedule, pockets=self.pockets,
                                   ahead_model=Model())

    def for_chunk(self):
        """A fresh scorer of the same choice: each chunk loads its own networks and tracks on its own.
        With others in view, a chunk takes the person its choice picks at the chunk's first frame."""
        twin = copy.copy(self)
        twin.finder = twin.matter = None
        return twin

    def start(self, footage):
        if self.finder is None:
            self.prepare()

    def stats(self):
        return self.finder.stats if self.finder is not None else None

    def score(self, frame):
        """One frame on its own (no look-ahead: its box is not smoothed over later frames)."""
        if self.finder is None:
            self.prepare()
        return self.matter(self.finder(frame)).full()

    def stream(self, frames):
        if self.finder is None:
            self.prepare()
        found = smooth_boxes(run_ahead(frames, self.finder, depth=4, name="peopletex-find"))
        for matte in run_ahead(self.matter.stream(found), depth=4, name="peopletex-matte"):
            yield matte.frame, matte.full()

    def notes(self, stats=()):
        stats = [s for s in stats if s is not None]
        if not stats:
            return []
        st = PersonStats(frames=sum(s.frames for s in stats), found=sum(s.found for s in stats),
                         with_others=sum(s.with_others for s in stats),
                         most_others=max(s.most_others for s in stats))
        if st.with_others < max(2, OTHERS_WARN * st.frames):
            return []  # a frame or two: the find pass mistaking something for a person
        more = "another person was" if st.most_others == 1 else f"up to {st.most_others} other people were"
        return [f"{more} in view in {st.with_others} of {st.frames} frames; the largest at the start was "
                "baked and tracked (choose another with --person left/right/centre/x,y or --roi)"]

    def finish_frame(self, frame, alpha, origin):
        return decontaminate(frame[..., :3], alpha), alpha  # no plate: against the local background
