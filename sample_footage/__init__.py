"""Sample footage: a drawn person performing known actions, with the truth known.

The test suite, the benchmarks and ``peopletex demo`` need footage of a person
that repeats a few actions, as the paper's actors did (section 2: "the actor is
recorded performing several combinations of the predefined sets of actions"),
without any file from outside the repository. :func:`generate` makes it: an
articulated 2-D figure (head, torso, upper and lower arms and legs, hands,
shoes) drawn with OpenCV's antialiased primitives over a green screen, a plain
wall or a textured plate, with seeded camera noise.

Every frame is rendered on demand from the script, so footage of any length
costs only its background, and the same seed gives the same bytes. The truth
comes with it: the person's alpha matte (:meth:`SampleFootage.mask`), the clean
plate (:attr:`SampleFootage.background`) and the action segments
(:attr:`SampleFootage.segments`).

The modules:

==================  ==========================================================
``figure``          the drawn person's build, a pose, the joints it puts it at
``actions``         the actions and how each one moves the pose; walks, rests
``paint``           drawing the figure into a frame and its mask
``backgrounds``     the green screen, the plain wall and the textured plate
``script``          scripts, the true segments, :func:`actions_found`
``footage``         :class:`SampleFootage` and :func:`generate`
``video``           :func:`write_video`: a video file or PNGs
``command``         the command line
==================  ==========================================================

Run ``python -m peopletex.sample_footage OUT.mp4`` to write a clip.
"""

from .actions import ACTION_SECONDS, ACTIONS, IDLE, MORE_ACTION_SECONDS, MORE_ACTIONS, STRIDE, WALKS
from .backgrounds import BACKGROUNDS
from .command import main
from .figure import FIGURES, Figure
from .footage import SampleFootage, generate
from .script import MIN_REPEATS, ScriptItem, Segment, actions_found, min_frames, walking_script
from .video import write_video

__all__ = [
    "ACTIONS",
    "actions_found",
    "ACTION_SECONDS",
    "BACKGROUNDS",
    "FIGURES",
    "Figure",
    "IDLE",
    "main",
    "MIN_REPEATS",
    "MORE_ACTIONS",
    "MORE_ACTION_SECONDS",
    "STRIDE",
    "WALKS",
    "SampleFootage",
    "ScriptItem",
    "Segment",
    "generate",
    "min_frames",
    "walking_script",
    "write_video",
]
