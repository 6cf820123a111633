"""Does each model do what a plain sentence says? Side by side over seeds, as a new user would try it.

    .venv/bin/python benchmarks/plain_prompts.py --model default --model OTHER_FOLDER [--seeds 8]

For every prompt below and every seed 0..N-1 (one text per generation, the duration given), the
measure a user would check (:func:`seqmotion.evaluation.label_following.measure_segment`):

* "a person turns left / right ninety degrees": the body's peak turn (degrees, left positive);
* "a person walks forward": metres travelled along the first frame's facing, and the ankles'
  height range per segment (the stepping a gliding walk lacks; the corpus lifts about 10 cm);
* "kicks with the left / right leg": which leg acts (``acting_side``), L or R;
* getting up after sitting, as a short script: "the person sits down on a chair" (3 s), then
  "he stands up and walks forward" (4 s); and the same sitting, "he waves with his right hand"
  (3 s), then "he stands up" (3 s): the body state of the last text's final 8 frames
  (``classify_state``: ST standing, SI sitting, ...);
* the README demo (``seqmotion demo``'s texts and durations) and the same with its last text
  given as two, "he stands up" (3 s) and "he walks forward" (4 s): metres walked along the
  facing in the last text;
* seven ways of asking to get up and walk (``GET_UP_WORDINGS``), each for 4 s after the demo's
  sitting and seated wave: metres walked in it.

Prints one table per measure, a row per model, and a summary row of how many seeds pass: a turn
within 30 degrees of its angle with the right sign, a walk of at least 70% of 4 s at 1 m/s, a
kick with the named leg, a script that ends standing, a demo or wording that walks at least 1.5 m at the end.
"""

from __future__ import annotations

import argparse
import logging

import numpy as np

from autoencoder_turns import ankle_lift  # the same lift measure, from the script beside this one
from seqmotion.cli.demo import DEMO_SCRIPT
from seqmotion.data.labels import BodyState, Side
from seqmotion.evaluation.context import acting_side, classify_state
from seqmotion.evaluation.label_following import measure_segment
from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline
from seqmotion.pipeline.script import parse_item

TURNS = (("a person turns left ninety degrees", 90.0), ("a person turns right ninety degrees", -90.0))
WALK = ("a person walks forward", 4.0)
KICKS = (("a person kicks with the left leg", Side.LEFT), ("a person kicks with the right leg", Side.RIGHT))
# (name, ((text, seconds), ...)): scripts whose last text gets up out of a seat.
GETTING_UP = (
    ("sit, then stand up and walk", (("the person sits down on a chair", 3.0),
                                     ("he stands up and walks forward", 4.0))),
    ("sit, wave, then stand up", (("the person sits down on a chair", 3.0), ("he waves with his right hand", 3.0),
                                  ("he stands up", 3.0))),
)
# The demo, and the demo with "he stands up and walks forward" given as two texts.
DEMO = tuple((item.text, item.seconds) for item in map(parse_item, DEMO_SCRIPT))
DEMOS = (("demo: metres walked in the last text", DEMO),
         ("demo, last text split in two: metres walked", (*DEMO[:-1], ("he stands up", 3.0),
                                                          ("he walks forward", 4.0))))
DEMO_WALK_M = 1.5  # what the demo test asks of the last text
# Ways of asking to get up and walk, each for 4 s after the demo's sitting and seated wave: the
# eleventh try's model read them all as a plain "he stands up" (docs/training.md, twelfth try).
SEATED = (("the person sits down on a chair", 3.0), ("he waves with his right hand", 3.0))
GET_UP_WORDINGS = ("he stands up and walks forward", "he stands up and then walks forward",
                   "he gets up and walks forward", "he stands up from the chair and walks forward",
                   "stand up and walk forward", "the person rises to his feet and walks straight ahead",
                   "he stands up from the chair and then walks forward two meters")
# (name, script) of every script whose last text should walk at least DEMO_WALK_M.
WALKING_OFF = (*DEMOS, *((f"after sitting and a wave, {text!r}: metres walked", (*SEATED, (text, 4.0)))
                         for text in GET_UP_WORDINGS))
# classify_state names, shortened for the table.
_STATE_CODE = {state: state.name[:2] for state in BodyState}


def _one(pipe: SequentialMotionPipeline, text: str, seconds: float, seed: int) -> np.ndarray:
    return pipe([text], [seconds], GenerationOptions(seed=seed)).motions[0].joints


def measure_model(model: str, seeds: int) -> dict[str, list]:
    """Every measure of the module docstring for ``model``, one value per seed."""
    pipe = SequentialMotionPipeline.from_pretrained(model, device="cpu")
    rows: dict[str, list] = {}
    for text, _ in TURNS:
        rows[text] = [measure_segment(_one(pipe, text, 3.0, s)).peak_turn_deg for s in range(seeds)]
    walks = [_one(pipe, WALK[0], WALK[1], s) for s in range(seeds)]
    rows["walk_m"] = [measure_segment(j).forward_m for j in walks]
    rows["ankle_lift_cm"] = [100 * ankle_lift(j) for j in walks]
    for text, _ in KICKS:
        rows[text] = [acting_side(_one(pipe, text, 3.0, s), "kick").name[0] for s in range(seeds)]
    for name, script in GETTING_UP:
        texts, seconds = [t for t, _ in script], [d for _, d in script]
        states = []
        for seed in range(seeds):
            motion = pipe(texts, seconds, GenerationOptions(seed=seed)).motions[0]
            last = motion.joints[motion.spans[-1].start:motion.spans[-1].end]
            states.append(_STATE_CODE[classify_state(last[-8:])])
        rows[name] = states
    for name, script in WALKING_OFF:
        texts, seconds = [t for t, _ in script], [d for _, d in script]
        metres = []
        for seed in range(seeds):
            motion = pipe(texts, seconds, GenerationOptions(seed=seed)).motions[0]
            metres.append(measure_segment(motion.joints[motion.spans[-1].start:motion.spans[-1].end]).forward_m)
        rows[name] = metres
    return rows


def passes(rows: dict[str, list]) -> dict[str, int]:
    """How many seeds do what the prompt says, per prompt."""
    counts = {text: sum(np.sign(v) == np.sign(angle) and abs(v - angle) <= 30 for v in rows[text])
              for text, angle in TURNS}
    counts[WALK[0]] = sum(m >= 0.7 * WALK[1] for m in rows["walk_m"])
    counts.update({text: sum(side == want.name[0] for side in rows[text]) for text, want in KICKS})
    counts.update({name: sum(state == _STATE_CODE[BodyState.STANDING] for state in rows[name])
                   for name, _ in GETTING_UP})
    counts.update({name: sum(m >= DEMO_WALK_M for m in rows[name]) for name, _ in WALKING_OFF})
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", action="append", required=True, help="model name or folder (repeat to compare)")
    parser.add_argument("--seeds", type=int, default=8)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    measured = {model: measure_model(model, args.seeds) for model in args.model}
    for key in next(iter(measured.values())):
        print(f"\n{key}")
        for model, rows in measured.items():
            values = rows[key]
            shown = " ".join(v if isinstance(v, str) else f"{v:.0f}" if "ninety" in key else f"{v:.1f}"
                             for v in values)
            print(f"  {model:<40} {shown}")
    print(f"\nseeds (of {args.seeds}) that do what the text says")
    for model, rows in measured.items():
        print(f"  {model:<40} " + "  ".join(f"{text.removeprefix('a person ')}: {n}"
                                           for text, n in passes(rows).items()))


if __name__ == "__main__":
    main()
