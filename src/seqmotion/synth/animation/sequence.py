"""Label sequence -> one continuous joint motion.

:func:`animate_sequence` checks that the labels chain (each segment starts in the state the
previous one ended in, every family is performed in a state it allows), performs each
segment (its prelude first, when it has one) with the performer of its family, and hands the
tracks to :func:`blend.assemble`.

Walking back: a label whose ``reference`` is ``WALK_BACK`` and whose family moves the root
walks to where the most recent displacing segment started (following a chain of
``KEEP_GOING`` segments back to its first), facing the goal (or keeping it straight behind
for ``direction=BACKWARD``; a side-step turns so the goal is on the stepping side). Its
``distance_m`` is then ignored: the real distance is known here, while the script only knows
the labels.

Keeping going: a locomotion label followed by ``KEEP_GOING`` labels of the same family is
performed as one gait over their combined frames (and distances) and cut back at the
boundaries, so the walker does not stop and restart in between.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from seqmotion.data.labels import FAMILY_BY_NAME, BodyState, Category, Reference, SegmentLabel
from seqmotion.errors import InputError
from seqmotion.skeleton import FPS
from seqmotion.synth.animation import actions, gait, poses, transitions
from seqmotion.synth.animation.blend import SequenceMotion, assemble
from seqmotion.synth.animation.style import Style
from seqmotion.synth.animation.track import Cue, SegmentTrack, rotate_xz, split

PERFORMERS = {**gait.PERFORMERS, **actions.PERFORMERS, **transitions.PERFORMERS}
_MIN_ACTION_FRAMES = 16  # what is left for the action after a prelude


def _check(labels: Sequence[SegmentLabel]) -> None:
    if not labels:
        raise InputError("animate_sequence needs at least one segment label")
    missing = sorted({label.family for label in labels} - set(PERFORMERS))
    if missing:
        raise InputError(f"no animation for action families {missing}")
    for k, label in enumerate(labels):
        family = label.spec
        state = label.state_before
        if label.prelude is not None:
            prelude = FAMILY_BY_NAME.get(label.prelude)
            if prelude is None or prelude.category is not Category.TRANSITION:
                raise InputError(f"segment {k}: prelude {label.prelude!r} is not a transition family")
            if state not in prelude.states:
                raise InputError(f"segment {k}: prelude {label.prelude!r} cannot start {state.value}")
            state = prelude.end_state
        if state not in family.states:
            raise InputError(f"segment {k}: {label.family!r} cannot be performed {state.value}")
        expected = family.end_state if family.category is Category.TRANSITION else state
        if label.state_after is not expected:
            raise InputError(f"segment {k}: {label.family!r} ends {expected.value}, "
                             f"but the label says {label.state_after.value}")
        if k and label.state_before is not labels[k - 1].state_after:
            raise InputError(f"segment {k} starts {label.state_before.value} but segment {k - 1} ends "
                             f"{labels[k - 1].state_after.value}")


class _Walker:
    """Where the body is in world coordinates as segments are laid end to end."""

    def __init__(self) -> None:
        self.origin = np.zeros(3)
        self.heading = 0.0
        self.starts: list[tuple[np.ndarray, SegmentLabel]] = []  # displacing segments and their start

    def advance(self, track: SegmentTrack) -> None:
        end = rotate_xz(track.root[-1] * np.array([1.0, 0.0, 1.0]), self.heading) + self.origin
        self.origin = end
        self.heading += float(track.yaw[-1])

    def remember(self, label: SegmentLabel) -> None:
        if label.spec.moves_root:
            self.starts.append((self.origin.copy(), label))

    def goal_for(self, label: SegmentLabel) -> np.ndarray | None:
        """Local (x, z) of the walk-back goal for ``label``, or None."""
        if label.reference is not Reference.WALK_BACK or not label.spec.moves_root or not self.starts:
            return None
        index = len(self.starts) - 1
        while index > 0 and self.starts[index][1].reference is Reference.KEEP_GOING:
            index -= 1
        local = rotate_xz(self.starts[index][0] - self.origin, -self.heading)
        return local[[0, 2]]


def _prelude_frames(label: SegmentLabel, style: Style) -> int:
    """Frames given to a label's prelude: its natural duration, leaving the action some frames."""
    seconds = transitions.PRELUDE_SECONDS[label.prelude]
    if label.spec.moves_root:
        seconds = transitions.PRELUDE_BEFORE_TRAVEL_SECONDS.get(label.prelude, seconds)
    wanted = round(seconds * FPS / style.tempo)
    return int(np.clip(wanted, 12, max(12, label.duration - _MIN_ACTION_FRAMES)))


def animate_sequence(labels: Sequence[SegmentLabel], rng: np.random.Generator, style: Style) -> SequenceMotion:
    """Animate ``labels`` back to back as one continuous motion on the 22-joint skeleton.

    Segment k lasts exactly ``labels[k].duration`` frames. The same labels, generator state and
    style always give the same arrays. Raises :class:`InputError` for labels that do not chain.
    """
    _check(labels)
    first = labels[0].state_before
    kneel_side = int(rng.integers(0, 2)) if first is BodyState.KNEELING else poses.LEFT
    stance = poses.stance(first, style, kneel_side)
    walker = _Walker()
    tracks: list[SegmentTrack] = []
    for run in _runs(labels):
        head = labels[run[0]]
        lengths = [labels[k].duration for k in run]
        if head.prelude is not None:
            lead = _prelude_frames(head, style)
            prelude = PERFORMERS[head.prelude](Cue(head.prelude, head, lead, stance, style), rng)
            stance = poses.stance(prelude.end_state, style, prelude.kneel_side)
            walker.advance(prelude)
            tracks.append(prelude)
            lengths[0] -= lead
        cue = Cue(head.family, _joined(labels, run), sum(lengths), stance, style, walker.goal_for(head),
                  segment_count=len(run))
        walker.remember(head)
        action = PERFORMERS[head.family](cue, rng)
        # A run performed as one is cut back into its segments; each piece carries on the last.
        for length in lengths[:-1]:
            piece, action = split(action, length)
            walker.advance(piece)
            tracks.append(piece)
        walker.advance(action)
        tracks.append(action)
        stance = poses.stance(action.end_state, style, action.kneel_side)
    boundaries = np.concatenate(([0], np.cumsum([label.duration for label in labels])[:-1]))
    return assemble(tracks, boundaries.tolist(), style)


def _runs(labels: Sequence[SegmentLabel]) -> list[list[int]]:
    """Indices of segments performed as one: a locomotion and the KEEP_GOING segments that continue it.

    Performing them together keeps the gait going across the boundary instead of stopping
    and starting again.
    """
    runs: list[list[int]] = []
    for k, label in enumerate(labels):
        previous = labels[k - 1] if k else None
        # A walk back stops at its goal (its distance is the goal's, not its label's), so what
        # keeps going after it is performed on its own; joined, it stood still at the goal.
        continues = (previous is not None and label.reference is Reference.KEEP_GOING and label.prelude is None
                     and label.family == previous.family and label.spec.moves_root
                     and labels[runs[-1][0]].reference is not Reference.WALK_BACK)
        if continues:
            runs[-1].append(k)
        else:
            runs.append([k])
    return runs


def _joined(labels: Sequence[SegmentLabel], run: list[int]) -> SegmentLabel:
    """The label a run is performed with: its first label, with distances and repetitions added up.

    Both are summed because the run is performed over all its segments' frames: with the head's
    count alone, a jump forward did all its jumps in the first segment and stood still through
    the "keep going" ones.
    """
    head = labels[run[0]]
    if len(run) == 1:
        return head
    distances = [labels[k].distance_m for k in run]
    repetitions = [labels[k].repetitions for k in run]
    return dataclasses.replace(
        head,
        distance_m=None if any(d is None for d in distances) else float(sum(distances)),  # type: ignore[arg-type]
        repetitions=None if any(r is None for r in repetitions) else int(sum(repetitions)),  # type: ignore[arg-type]
    )
