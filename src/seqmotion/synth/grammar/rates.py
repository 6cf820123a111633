"""How often the caption grammar uses optional wording: one table of rates.

Kept on its own because both halves of the grammar read it: :mod:`.slots` for the label's
optional parameters (speed, count, distance, ...), :mod:`.engine` for the sentence around
them (subject, opener, body state, manner).
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class MentionRates:
    """How often optional wording is used (1.0 = always)."""

    marked_speed: float = 0.85  # slow or fast
    normal_speed: float = 0.25
    repetitions: float = 0.8
    amplitude: float = 0.85  # small or large; a normal amplitude is never worded
    forward: float = 0.7  # forward is the default way to move, so it often goes unsaid
    distance: float = 0.6
    duration: float = 0.5
    standing_state: float = 0.1  # "while standing"
    # A carried-over non-standing state is named only part of the time, so the same text
    # ("a man waves") is seen seated and standing and only the previous text tells which
    # (the paper's motivating case). Templates that name the state themselves always do.
    other_state: float = 0.4
    state_prefix: float = 0.35  # "sitting on a chair, a man waves" rather than "... while seated"
    opener: float = 0.25  # "then", "next", ... when there is a previous segment
    digits: float = 0.3  # "4 times" rather than "four times"
    vague_count: float = 0.1  # "several times"
    pronoun_subject: float = 0.15  # "he", "she" after a previous segment
    indefinite_subject: float = 0.1  # "someone"
    subject_adjective: float = 0.25  # "a tall woman"
    manner: float = 0.1  # "gracefully", "stiffly": how, not how fast
    bare_prelude: float = 0.5  # "stands up and walks" without "from the chair" (version 6)


RATES = MentionRates()
