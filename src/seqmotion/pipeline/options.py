"""How to generate: one frozen, validated :class:`GenerationOptions` passed whole to every layer.

The one-shot call, the streaming session and the low-level :class:`~seqmotion.pipeline.stream.GenerationStream`
read the same object, so a choice is spelled, defaulted and checked in one place.
"""

from __future__ import annotations

import dataclasses
import secrets
from typing import Literal, get_args

import numpy as np

from seqmotion.errors import InputError
from seqmotion.model import check_temperature

Decoding = Literal["joint", "segment"]
DECODINGS: tuple[str, ...] = get_args(Decoding)

# One batch holds every sample of a request; beyond this the memory of long scripts explodes.
MAX_NUM_SAMPLES = 256
MAX_SEED = 2**63 - 1

# The pipeline samples the prior as trained, as the paper does (§3.3). Lower temperatures smooth
# the transitions but cost realism and variety (docs/generation.md measures both).
DEFAULT_TEMPERATURE = 1.0


def resolve_seed(seed: int | None) -> int:
    """``seed`` checked (an int in [0, 2**63)), or a fresh random seed for None (recorded in the result)."""
    if seed is None:
        return secrets.randbits(63)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise InputError(f"seed must be an integer or None, got {seed!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise InputError(f"seed must be in [0, {MAX_SEED}], got {seed}")
    return int(seed)


def _check_flag(name: str, value: object) -> None:
    if not isinstance(value, bool):
        raise InputError(f"{name} must be True or False, got {value!r}")


@dataclasses.dataclass(frozen=True)
class GenerationOptions:
    """Every choice of one generation request, checked when it is made.

    * ``seed``: the random seed (None: a fresh one, drawn when generation starts and recorded in
      the result). Each segment's noise and each estimated duration come from their own streams
      under this seed, so a result depends only on the seed and on what came before it.
    * ``num_samples``: motions generated together as one batch, 1 to :data:`MAX_NUM_SAMPLES`; a
      result is reproduced by the same seed *and* the same ``num_samples``.
    * ``temperature``: scale of the prior's sampling noise; 1 samples as trained, 0 takes the
      prior's mean (see :func:`~seqmotion.model.check_temperature`).
    * ``decoding``: ``"joint"`` decodes the snippet codes as one sequence across text boundaries;
      ``"segment"`` decodes every segment on its own, as the official code does (the decoder then
      sees zero padding on both sides of every boundary, which shows as a jump there).
    * ``slerp``: the official Slerp post-processing at every segment boundary (it implies
      segment decoding: the gap it fills is where the joint decode would join the segments);
      ``linear_slerp`` makes it the official code's linear interpolation of every dim, rotations
      included (:mod:`seqmotion.pipeline.slerp`).
    * ``resolve_references``: generate a text that only asks for the other side ("now with the
      other hand") as the previous text with its sides swapped (:mod:`seqmotion.pipeline.references`).
    * ``foot_lock``: hold planted feet still, using the model's predicted foot contacts
      (:mod:`seqmotion.pipeline.foot_lock`); it changes the joints only, never the features.
    """

    seed: int | None = 0
    num_samples: int = 1
    temperature: float = DEFAULT_TEMPERATURE
    decoding: Decoding = "joint"
    slerp: bool = False
    linear_slerp: bool = False
    resolve_references: bool = True
    foot_lock: bool = True

    def __post_init__(self) -> None:
        if self.seed is not None:
            object.__setattr__(self, "seed", resolve_seed(self.seed))
        n = self.num_samples
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_NUM_SAMPLES:
            raise InputError(f"num_samples must be an integer in [1, {MAX_NUM_SAMPLES}], got {n!r}")
        object.__setattr__(self, "num_samples", int(n))
        object.__setattr__(self, "temperature", check_temperature(self.temperature))
        if self.decoding not in DECODINGS:
            raise InputError(f"decoding must be one of {', '.join(DECODINGS)}, got {self.decoding!r}")
        for name in ("slerp", "linear_slerp", "resolve_references", "foot_lock"):
            _check_flag(name, getattr(self, name))
        if self.linear_slerp and not self.slerp:
            raise InputError("linear_slerp changes how slerp interpolates; it needs slerp=True")

    @property
    def decodes_jointly(self) -> bool:
        """Whether the codes are decoded as one sequence (joint decoding, and no Slerp gaps)."""
        return self.decoding == "joint" and not self.slerp

    def with_seed(self) -> GenerationOptions:
        """These options with a concrete seed (a fresh one drawn if ``seed`` is None)."""
        return self if self.seed is not None else dataclasses.replace(self, seed=resolve_seed(None))

    @classmethod
    def of(cls, options: GenerationOptions | None) -> GenerationOptions:
        """``options``, or the defaults for None; anything else is an InputError (the boundary check
        of every method that takes options, so an old ``pipe(texts, durations, 3)`` says what to do)."""
        if options is None:
            return cls()
        if not isinstance(options, cls):
            raise InputError(f"options must be a GenerationOptions (or None for the defaults), got {options!r}; "
                             "e.g. GenerationOptions(seed=3)")
        return options

    def replace(self, **changes: object) -> GenerationOptions:
        """A copy with ``changes`` applied and checked (an unknown name is a TypeError)."""
        return dataclasses.replace(self, **changes)
