"""A learned whole-person matte, for footage with no plate and no screen.

Beyond the paper's section 2.1 (background subtraction, keying, colour
tracking): MediaPipe's selfie segmentation model (shipped in
:mod:`peopletex.bake.models`) gives the probability that each pixel is a
person. It runs twice per frame:

1. **find** (:class:`PersonFinder`): on the whole frame, letterboxed to the
   model's 256x256 square, to find the people in view; the one baked is
   chosen once (largest, or by ``--person``) and then tracked from frame to
   frame;
2. **matte** (:class:`PersonMatter`): on a square crop around that person, so
   the model's 256 pixels span the person instead of the frame; the result is
   scaled up to source resolution and its edge refined there with a guided
   filter whose guide is the frame itself, so hair, fingers and feet follow
   the image instead of a 256-pixel blur; then, where it is needed, a closer
   look at the legs and feet (:mod:`.lower_body`) and the cut of background
   pockets (:mod:`.pockets`).

Steadiness: the crop holds still while the person stays well inside it (a
crop that moved every frame would resample the model's input and make the
edge shimmer), and where the frame itself has not changed since the last
frame the matte is blended with the last one, so still parts of the body do
not flicker. The choices (margins, radius, blend) are measured in
``bench/person_matte.py``; the table is in docs/baking.md.

Each stage keeps state from one frame to the next and so sees frames in
order; the two stages run on their own threads (:func:`~.stages.run_ahead`),
each with its own network, so the two cores of a small machine work at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import BakeError
from .guided_filter import GuideWindows, guided_filter, reduction
from .models import MODELS, load_net

MODEL = "selfie_segmentation"
FIND_THRESHOLD = 0.5  # probability above which pass 1 counts a pixel as a person
MIN_PERSON = 0.002  # smallest person pass 1 keeps, as a fraction of the frame area
OTHER_SHARE = 0.25  # others at least this share of the chosen person's area count as people in view
OTHERS_WARN = 0.05  # the bake warns of others in view in at least this share of frames
TRACK_SHARE = 0.3  # when tracking, candidates of at least this share of the last area are considered
CROP_MARGIN = 1.3  # the crop's side over the longer side of the person's box
CROP_SLACK = 0.04  # the crop holds while the box keeps this share of its side from every edge
CROP_SHRINK = 0.8  # ... and while the wanted side stays above this share of the crop's
GUIDE_RADIUS = 4.0  # guided-filter radius in model cells (source pixels per model pixel)
GUIDE_EPS = 0.005  # guided-filter regularisation, in (guide / 255) squared
GUIDE_SCALE = 4  # the guided filter's coefficients are made at 1/4 of the size (docs/baking.md)
STILL_LEVEL = 4.0  # grey levels: a pixel that changed less since the last frame is still
STILL_BLEND = 0.4  # weight of the new matte on still pixels (the rest is the last frame's)

SMOOTH_FRAMES = 3  # pass 1's boxes are a running median over this many frames either side
KEEP_OVERLAP = 0.3  # the last matte's box joins the crop while it overlaps pass 1's box this much
KEEP_INSIDE = 0.8  # ... or while this share of pass 1's box lies inside it (pass 1 saw a part of the person)

CHOICES = ("largest", "left", "right", "centre")


@dataclass(frozen=True)
class Person:
    """One person found by pass 1, in frame pixels."""

    box: tuple[int, int, int, int]  # x, y, w, h
    area: float  # pixels
    centre: tuple[float, float]


@dataclass
class Found:
    """Pass 1's answer for one frame: the frame, the person baked (or None) and how many others."""

    frame: np.ndarray
    person: Person | None
    others: int = 0


@dataclass
class PersonStats:
    """What the finder saw over the clip, for the bake's summary."""

    frames: int = 0
    found: int = 0
    with_others: int = 0
    most_others: int = 0


def parse_person(spec: str | None) -> str | tuple[float, float]:
    """``--person``: largest, left, right, centre, or 'x,y' (a point on the person in source pixels)."""
    if spec is None or spec == "largest":
        return "largest"
    if spec == "center":
        return "centre"
    if spec in CHOICES:
        return spec
    try:
        x, y = (float(v) for v in spec.split(","))
        if not (np.isfinite(x) and np.isfinite(y) and x >= 0 and y >= 0):
            raise ValueError
    except ValueError:
        raise BakeError(
            f"--person {spec!r} is neither one of {', '.join(CHOICES)} nor 'x,y' "
            "(a point on the person in source pixels, for example 320,200)"
        ) from None
    return (x, y)


class Model:
    """The selfie model on a BGR image of any size: a (side, side) probability in [0, 1].

    One instance per thread: an OpenCV network is not shared between threads.
    """

    def __init__(self, net: cv2.dnn.Net | None = None):
        self.net = net if net is not None else load_net(MODEL)
        self.side = MODELS[MODEL].input_side

    def __call__(self, bgr: np.ndarray) -> np.ndarray:
        return self.on_input(to_side(bgr, self.side))

    def on_input(self, img: np.ndarray) -> np.ndarray:
        """The probability for an image already of the model's input size (BGR, side x side)."""
        self.net.setInput(cv2.dnn.blobFromImage(img, 1 / 255, swapRB=True))
        out = self.net.forward()
        return np.clip(out.reshape(self.side, self.side), 0.0, 1.0)


def to_side(bgr: np.ndarray, side: int) -> np.ndarray:
    """``bgr`` resized to side x side: area averaging where it shrinks, bilinear otherwise."""
    shrink = bgr.shape[0] > side or bgr.shape[1] > side
    return cv2.resize(bgr, (side, side), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def model_square(frame: np.ndarray, side: int) -> np.ndarray:
    """The frame (its first three channels) centred on a black square and shrunk to the model's
    ``side`` (area averaging; enlarged bilinearly where it is smaller).

    Where the bands' edges fall on the edges of the model's cells (1280x720 to 256: cells of
    5 x 5 pixels, bands of 280 rows; 640x360: cells of 2.5 pixels, bands of 140 rows), every
    cell averages either the frame or black, so the frame alone is shrunk and pasted on black:
    the same pixels (the cells' edges, at multiples of the square's side over ``side``, a power
    of two, are exact in floating point, so the shrink weighs the same pixels alike), without
    building the square and shrinking its bands."""
    h, w = frame.shape[:2]
    s = max(h, w)
    x0, y0 = (s - w) // 2, (s - h) // 2
    if s > side and side & (side - 1) == 0 and all(v * side % s == 0 for v in (x0, y0, w, h)):
        out = np.zeros((side, side, 3), np.uint8)
        out[y0 * side // s : (y0 + h) * side // s, x0 * side // s : (x0 + w) * side // s] = cv2.resize(
            np.ascontiguousarray(frame[..., :3]), (w * side // s, h * side // s), interpolation=cv2.INTER_AREA)
        return out
    square = cv2.copyMakeBorder(np.ascontiguousarray(frame[..., :3]), y0, s - h - y0, x0, s - w - x0,
                                cv2.BORDER_CONSTANT, value=(0, 0, 0))
    return to_side(square, side)


class PersonFinder:
    """Pass 1: the people in the whole frame, and the one baked, tracked from frame to frame."""

    def __init__(self, model: Model, choose: str | tuple[float, float] = "largest"):
        self.model = model
        self.choose = choose
        self.last: Person | None = None
        self.stats = PersonStats()

    def people(self, frame: np.ndarray) -> list[Person]:
        """Everyone pass 1 finds in ``frame``, largest first."""
        h, w = frame.shape[:2]
        s = max(h, w)
        x0, y0 = (s - w) // 2, (s - h) // 2
        prob = self.model.on_input(model_square(frame, self.model.side))
        k = self.model.side / s  # model pixels per frame pixel
        px0, py0 = int(x0 * k), int(y0 * k)
        part = prob[py0 : py0 + max(1, round(h * k)), px0 : px0 + max(1, round(w * k))]
        binary = (part > FIND_THRESHOLD).view(np.uint8)
        n, _, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8)
        out = []
        for i in range(1, n):
            area = stats[i, cv2.CC_STAT_AREA] / (k * k)
            if area < MIN_PERSON * h * w:
                continue
            bx, by, bw, bh = (stats[i, :4] / k)
            box = (int(bx), int(by), int(np.ceil(bw)) + 1, int(np.ceil(bh)) + 1)
            out.append(Person(box, float(area), (float(centroids[i][0] / k), float(centroids[i][1] / k))))
        return sorted(out, key=lambda p: -p.area)

    def _first(self, people: list[Person], width: int) -> Person:
        if self.choose == "largest":
            return people[0]
        big = [p for p in people if p.area >= OTHER_SHARE * people[0].area]
        if self.choose == "left":
            return min(big, key=lambda p: p.centre[0])
        if self.choose == "right":
            return max(big, key=lambda p: p.centre[0])
        if self.choose == "centre":
            return min(big, key=lambda p: abs(p.centre[0] - width / 2))
        px, py = self.choose
        return min(big, key=lambda p: np.hypot(p.centre[0] - px, p.centre[1] - py))

    def __call__(self, frame: np.ndarray) -> Found:
        people = self.people(frame)
        self.stats.frames += 1
        if not people:
            return Found(frame, None)
        if self.last is None:
            person = self._first(people, frame.shape[1])
        else:
            near = [p for p in people if p.area >= TRACK_SHARE * self.last.area] or people
            lx, ly = self.last.centre
            person = min(near, key=lambda p: np.hypot(p.centre[0] - lx, p.centre[1] - ly))
        self.last = person
        others = sum(1 for p in people if p is not person and p.area >= OTHER_SHARE * person.area)
        self.stats.found += 1
        self.stats.with_others += others > 0
        self.stats.most_others = max(self.stats.most_others, others)
        return Found(frame, person, others)


def smooth_boxes(found, half: int = SMOOTH_FRAMES):
    """Pass 1's answers with each box replaced by the running median of its neighbours' boxes.

    At full-body scale pass 1 now and then joins the person to a neighbour or
    to the scenery for a frame, or loses the head; the median over ``half``
    frames either side (frames with the person found) removes such one-frame
    jumps. A generator: it yields each frame ``half`` frames late.
    """
    buf: list[Found] = []
    for item in found:
        buf.append(item)
        if len(buf) > 2 * half + 1:
            buf.pop(0)
        if len(buf) > half:
            yield _median_of(buf, len(buf) - 1 - half)
    for k in range(max(0, len(buf) - half), len(buf)):
        yield _median_of(buf, k)


def _median_of(buf: list[Found], k: int) -> Found:
    item = buf[k]
    if item.person is None:
        return item
    boxes = np.array([[b.person.box[0], b.person.box[1], b.person.box[0] + b.person.box[2],
                       b.person.box[1] + b.person.box[3]] for b in buf if b.person is not None], float)
    x0, y0, x1, y1 = np.median(boxes, axis=0)
    box = (int(round(x0)), int(round(y0)), max(1, int(round(x1 - x0))), max(1, int(round(y1 - y0))))
    return Found(item.frame, Person(box, item.person.area, item.person.centre), item.others)


def box_overlap(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> float:
    """Intersection over union of two x, y, w, h boxes."""
    ix = max(0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = ix * iy
    return inter / max(1, a[2] * a[3] + b[2] * b[3] - inter)


def box_inside(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> float:
    """The share of x, y, w, h box ``a``'s area that lies inside box ``b``."""
    ix = max(0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    return ix * iy / max(1, a[2] * a[3])


def box_union(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    x0, y0 = min(a[0], b[0]), min(a[1], b[1])
    return (x0, y0, max(a[0] + a[2], b[0] + b[2]) - x0, max(a[1] + a[3], b[1] + b[3]) - y0)


@dataclass
class Crop:
    """A square region of the frame (it may reach past the frame's edges)."""

    x: int
    y: int
    side: int

    def holds(self, box: tuple[int, int, int, int], wanted: int) -> bool:
        """Whether this crop still fits a person with ``box`` who would want a crop of side ``wanted``."""
        x, y, w, h = box
        slack = CROP_SLACK * self.side
        inside = (x >= self.x + slack and y >= self.y + slack and x + w <= self.x + self.side - slack
                  and y + h <= self.y + self.side - slack)
        return inside and CROP_SHRINK * self.side <= wanted <= self.side


def crop_around(box: tuple[int, int, int, int], margin: float = CROP_MARGIN) -> Crop:
    """The square crop centred on ``box``, ``margin`` times its longer side."""
    x, y, w, h = box
    side = max(8, int(np.ceil(margin * max(w, h))))
    return Crop(int(round(x + w / 2 - side / 2)), int(round(y + h / 2 - side / 2)), side)


def cut(frame: np.ndarray, crop: Crop) -> np.ndarray:
    """The crop's pixels of a BGR frame, black where it reaches past the frame."""
    h, w = frame.shape[:2]
    x0, y0, x1, y1 = max(0, crop.x), max(0, crop.y), min(w, crop.x + crop.side), min(h, crop.y + crop.side)
    out = np.zeros((crop.side, crop.side, 3), np.uint8)
    if x1 > x0 and y1 > y0:
        out[y0 - crop.y : y1 - crop.y, x0 - crop.x : x1 - crop.x] = frame[y0:y1, x0:x1, :3]
    return out


def guide_windows(guide: np.ndarray, radius: int, eps: float = GUIDE_EPS,
                  scale: int = GUIDE_SCALE) -> GuideWindows | None:
    """The guide's own part of :func:`guided_refine` with these arguments, made beforehand (None
    where it uses OpenCV's exact filter, which makes its own)."""
    s = reduction(int(radius), scale)
    return None if s == 1 else GuideWindows(np.ascontiguousarray(guide), int(radius), eps * 255.0 * 255.0, s)


def guided_refine(guide: np.ndarray, prob: np.ndarray, radius: int, eps: float = GUIDE_EPS,
                  scale: int = GUIDE_SCALE, windows: GuideWindows | None = None) -> np.ndarray:
    """The probability's edge moved onto the image's edges: a guided filter (He et al., 2010).

    ``guide`` is BGR uint8, ``prob`` float32 in [0, 1] of the same size;
    ``eps`` is in units of (guide / 255) squared. The filter's coefficients
    are made at 1/``scale`` of the size where the window allows
    (:mod:`.guided_filter`); at scale 1 it is OpenCV's exact filter.
    ``windows``: :func:`guide_windows` of the same arguments, where already made.
    Returns float32 in [0, 1].
    """
    guide = np.ascontiguousarray(guide)
    s = reduction(int(radius), scale)
    if s == 1:
        out = cv2.ximgproc.guidedFilter(guide, prob, int(radius), eps * 255.0 * 255.0)
    else:
        out = guided_filter(guide, prob, int(radius), eps * 255.0 * 255.0, s, windows)
    return np.clip(out, 0.0, 1.0, out=out)


@dataclass
class PersonMatte:
    """Pass 2's answer: the person's probability in a region of the frame."""

    frame: np.ndarray
    prob: np.ndarray | None  # (h, w) float32 over the region, None when no person
    origin: tuple[int, int] = (0, 0)  # (x0, y0) of the region in the frame
    others: int = 0

    def full(self) -> np.ndarray:
        """The probability over the whole frame, float32 (zero outside the region)."""
        h, w = self.frame.shape[:2]
        out = np.zeros((h, w), np.float32)
        if self.prob is not None:
            x0, y0 = self.origin
            ph, pw = self.prob.shape
            out[y0 : y0 + ph, x0 : x0 + pw] = self.prob
        return out


@dataclass
class PersonMatter:
    """Pass 2: the model on a steady square crop around the person, refined at source resolution.

    Called on one frame at a time, or over a stream of pass 1's answers (:meth:`stream`), where,
    with ``ahead`` and a second network (``ahead_model``), the model's look at the next frame is
    made on a helper thread while this one finishes the frame before: on the crop the next frame
    will have if it holds (most frames), kept only where the next frame does get that crop, so
    the mattes are the same as frame by frame."""

    model: Model
    refine: str = "guided"  # or "none": the model's output scaled up, for comparison
    steady: bool = True  # hold the crop and blend still pixels with the last frame
    guide_scale: int = GUIDE_SCALE  # the guided filter's coefficients at 1/guide_scale of the size
    lower: bool = True  # a closer look at the legs and feet (bake/lower_body.py): a third model pass where it is needed
    lower_schedule: bool = True  # ... reused while its pixels are still, and waiting where it does little
    pockets: bool = True  # background pockets inside the outline cut by colour (bake/pockets.py)
    ahead: bool = True  # the frame's own work (the guide's windows, colours, grey) made on a helper thread
    ahead_model: Model | None = None  # the helper's own network: the next frame's look made ahead in stream()
    looked_ahead: int = 0  # frames whose look made ahead was kept
    _lower: object = field(default=None, repr=False)
    _helper: object = field(default=None, repr=False)  # the helper thread's executor, made when first needed
    _next: tuple | None = field(default=None, repr=False)  # (frame, crop, future) of the look made ahead
    _crop: Crop | None = field(default=None, repr=False)
    _last: tuple | None = field(default=None, repr=False)  # (crop, 5 x 5 mean of the grey, prob) of the last frame
    _box: tuple | None = field(default=None, repr=False)  # the person's box in the last matte

    def __post_init__(self):
        if self.lower:
            from .lower_body import LowerBodyPass

            self._lower = LowerBodyPass(self.model, steady=self.steady, refine=self.refine,
                                        guide_scale=self.guide_scale, schedule=self.lower_schedule)

    def _crop_for(self, box: tuple[int, int, int, int], last_box: tuple | None) -> Crop:
        """The crop of a frame whose pass 1 box is ``box``, ``last_box`` the last matte's box."""
        # Pass 1 sees the person at a quarter of the detail; the last matte's
        # box (the head pass 1 missed, a hand, the legs it lost under raised arms)
        # joins it while it is the same person.
        if last_box is not None and (box_overlap(box, last_box) >= KEEP_OVERLAP
                                     or box_inside(box, last_box) >= KEEP_INSIDE):
            box = box_union(box, last_box)
        wanted = crop_around(box)
        if self.steady and self._crop is not None and self._crop.holds(box, wanted.side):
            return self._crop
        return wanted

    def _pool(self):
        if self._helper is None:
            from concurrent.futures import ThreadPoolExecutor

            self._helper = ThreadPoolExecutor(1, thread_name_prefix="peopletex-matte-ahead")
        return self._helper

    def stream(self, found):
        """:meth:`__call__` on each of pass 1's answers in turn, each told the next."""
        end = object()
        it = iter(found)
        try:
            item = next(it, end)
            while item is not end:
                following = next(it, end)
                yield self(item, None if following is end else following)
                item = following
        finally:
            self.close()

    def __call__(self, found: Found, following: Found | None = None) -> PersonMatte:
        """The matte of ``found``; ``following``: pass 1's answer for the next frame, whose look is
        then made ahead where :attr:`ahead_model` is given."""
        frame = found.frame
        made, self._next = self._next, None
        if found.person is None:
            self._crop = self._last = self._box = None
            if self._lower is not None:
                self._lower.reset()
            return PersonMatte(frame, None)
        self._crop = crop = self._crop_for(found.person.box, self._box)
        h, w = frame.shape[:2]
        x0, y0 = max(0, crop.x), max(0, crop.y)
        x1, y1 = min(w, crop.x + crop.side), min(h, crop.y + crop.side)
        if made is not None and made[0] is frame and made[1] == crop:
            prob, (guide, windows, lab, grey) = made[2].result()
            self.looked_ahead += 1
        else:
            # what needs the frame alone is made on the helper thread while this one runs the
            # model (unless the helper is still busy with a look made ahead for nothing)
            job = None
            if self.ahead and (made is None or made[2].done()):
                job = self._pool().submit(self._prepare, frame, crop)
            prob = self._look(self.model, frame, crop)
            guide, windows, lab, grey = job.result() if job is not None else self._prepare(frame, crop)
        if following is not None and following.person is not None and self.ahead and self.ahead_model is not None:
            # the next frame's crop as it will be if this frame's box does not change it
            guess = self._crop_for(following.person.box, self._box)
            self._next = (following.frame, guess, self._pool().submit(self._ahead, following.frame, guess))
        if self.refine == "guided":
            radius = max(2, round(GUIDE_RADIUS * (crop.side / self.model.side)))  # in model cells
            prob = guided_refine(guide, prob, radius, scale=self.guide_scale, windows=windows)
        if self._lower is not None:
            prob = self._lower(frame, prob, (x0, y0))
        if self.pockets:
            from .pockets import cut_pockets

            prob = cut_pockets(guide, prob, lab)
        if self.steady:
            if self._last is not None and self._last[0] == crop:
                still = cv2.absdiff(grey, self._last[1]) < STILL_LEVEL
                blended = STILL_BLEND * prob
                blended += (1 - STILL_BLEND) * self._last[2]
                prob = np.where(still, blended, prob)
            self._last = (crop, grey, prob)
        self._box = largest_box(prob, FIND_THRESHOLD, (x0, y0))
        return PersonMatte(frame, prob, (x0, y0), found.others)

    def _region(self, frame: np.ndarray, crop: Crop) -> tuple[int, int, int, int]:
        h, w = frame.shape[:2]
        return max(0, crop.x), max(0, crop.y), min(w, crop.x + crop.side), min(h, crop.y + crop.side)

    def _look(self, model: Model, frame: np.ndarray, crop: Crop) -> np.ndarray:
        """The model's probability on ``crop``, scaled up to source pixels, over its part inside the frame."""
        x0, y0, x1, y1 = self._region(frame, crop)
        prob = model(cut(frame, crop))
        prob = cv2.resize(prob, (crop.side, crop.side), interpolation=cv2.INTER_LINEAR)
        return np.ascontiguousarray(prob[y0 - crop.y : y1 - crop.y, x0 - crop.x : x1 - crop.x])

    def _ahead(self, frame: np.ndarray, crop: Crop):
        """The look at a frame made ahead (on the helper thread, with its own network), and its own work."""
        return self._look(self.ahead_model, frame, crop), self._prepare(frame, crop)

    def _prepare(self, frame: np.ndarray, crop: Crop):
        """What the matte of ``frame`` on ``crop`` needs of the frame alone: the guide (the pixels
        of the crop's part inside the frame), the guided filter's windows over it, its colours on
        the pockets' grid and the 5 x 5 mean of its grey (the still pixels' test); None for those
        not used."""
        x0, y0, x1, y1 = self._region(frame, crop)
        guide = np.ascontiguousarray(frame[y0:y1, x0:x1, :3])
        windows = None
        if self.refine == "guided":
            radius = max(2, round(GUIDE_RADIUS * (crop.side / self.model.side)))
            windows = guide_windows(guide, radius, scale=self.guide_scale)
        lab = None
        if self.pockets:
            from .pockets import grid_colours

            lab = grid_colours(guide)
        grey = cv2.blur(cv2.cvtColor(guide, cv2.COLOR_BGR2GRAY), (5, 5)) if self.steady else None
        return guide, windows, lab, grey

    def close(self) -> None:
        """Stop the helper thread, after the work it holds (a later frame starts it again)."""
        self._next = None
        if self._helper is not None:
            self._helper.shutdown(wait=True)
            self._helper = None


def largest_box(score: np.ndarray, threshold: float, origin: tuple[int, int] = (0, 0),
                max_side: int | None = None) -> tuple[int, int, int, int] | None:
    """The x, y, w, h box of the largest component of ``score > threshold``, offset by ``origin``.

    With ``max_side``, components are found on every f-th pixel, f chosen so
    the grid is at most about ``max_side`` a side (a box, not an outline, is wanted).
    None when nothing is above the threshold.
    """
    f = 1 if max_side is None else max(1, max(score.shape) // max_side)
    small = np.ascontiguousarray(score[::f, ::f] > threshold).view(np.uint8)
    n, _, stats, _ = cv2.connectedComponentsWithStats(small, connectivity=8)
    if n < 2:
        return None
    i = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, w, h = (int(v) * f for v in stats[i, :4])
    return (origin[0] + x, origin[1] + y, w, h)
