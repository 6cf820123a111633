"""The generation engine: where a batch of motions stands, and how the next text continues it.

Randomness: every segment draws its latent noise from its own generator, seeded from
``(seed, segment index)``, and every estimated duration from ``(seed, text index)``. A result
therefore depends only on the seed and on what came before it, which is why a streaming
session (:mod:`seqmotion.pipeline.session`) reproduces the one-shot call exactly. Samples of a
``num_samples`` call are generated as one batch; the batch shares these generators, so a
result is reproduced by the same seed *and* the same ``num_samples``.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import torch

from seqmotion.errors import InputError
from seqmotion.pipeline.options import GenerationOptions
from seqmotion.pipeline.references import resolve_side_reference
from seqmotion.pipeline.script import UNIT_LENGTH, ScriptItem
from seqmotion.pipeline.slerp import fill_gap

if TYPE_CHECKING:
    from seqmotion.pipeline.pipeline import SequentialMotionPipeline

log = logging.getLogger(__name__)

# Tags that keep the noise and the length draws on separate random streams.
_NOISE_STREAM = 0
_LENGTH_STREAM = 1

# Joint decoding: the decoder's two stride-2 transposed convolutions make the last 4 frames (one
# snippet) of a segment depend on the code after it, and a segment's frames depend on at most the
# 2 codes before them. So the next segment is decoded after the previous one's last 2 codes, and
# the previous segment's last 4 frames are replaced by that decode (exactly what decoding all
# codes as one sequence gives).
SEAM_CONTEXT_CODES = 2
PROVISIONAL_FRAMES = UNIT_LENGTH


def derived_generator(seed: int, stream: int, index: int) -> torch.Generator:
    """A CPU generator for draw ``index`` of random stream ``stream`` under ``seed`` (independent streams)."""
    state = np.random.SeedSequence([seed, stream, index]).generate_state(1, dtype=np.uint64)
    return torch.Generator().manual_seed(int(state[0]))


@dataclasses.dataclass(repr=False)
class GenerationStream:
    """Where a batch of motions stands after everything generated so far; :meth:`add` continues it.

    The one-shot call and the streaming session both drive one of these, so they do exactly
    the same computation. Obtain it from :meth:`SequentialMotionPipeline.stream`.

    ``segments[b]`` holds sample b's de-normalised segments (frames, 263) in order. With joint
    decoding (``options.decodes_jointly``) the last :data:`PROVISIONAL_FRAMES` frames of the
    latest segment are replaced when the next segment is added, the rest never changes. ``batch``
    is ``options.num_samples`` for a request, or the number of test pairs when the evaluation
    drives :meth:`add_segment` with a different text per sample.
    """

    pipeline: SequentialMotionPipeline
    options: GenerationOptions  # with a concrete seed
    batch: int
    previous_texts: list[str] | None = None  # one per sample, as the model read them
    previous_codes: torch.Tensor | None = None  # (B, N, C) codes of the last generated segment
    previous_counts: torch.Tensor | None = None  # (B,) how many of them are real
    segments: list[list[np.ndarray]] = dataclasses.field(default_factory=list)
    model_texts: list[str] = dataclasses.field(default_factory=list)  # per added text, what sample 0's model read
    num_texts: int = 0
    num_segments: int = 0

    def __post_init__(self) -> None:
        if self.options.seed is None:
            raise InputError("a generation stream needs a concrete seed (GenerationOptions.with_seed)")
        if isinstance(self.batch, bool) or not isinstance(self.batch, int) or self.batch < 1:
            raise InputError(f"batch must be a positive integer, got {self.batch!r}")
        self.segments = [[] for _ in range(self.batch)]

    @property
    def seed(self) -> int:
        return self.options.seed

    @property
    def provisional_frames(self) -> int:
        """How many frames at the end of the motion the next :meth:`add` may still change."""
        return PROVISIONAL_FRAMES if self.options.decodes_jointly and self.num_segments > 0 else 0

    def add(self, item: ScriptItem, pieces: tuple[int, ...] | None) -> int:
        """Generate ``item`` as segments of ``pieces`` snippets (None: estimated, one segment).

        Appends the new segments to :attr:`segments` and returns how many there are. With
        ``options.resolve_references``, a pure side reference is generated as the previous text with
        its sides swapped (:mod:`seqmotion.pipeline.references`); :attr:`model_texts` records it.
        """
        pipe = self.pipeline
        texts = self._model_texts(item.text)
        if pieces is None:
            lengths = derived_generator(self.seed, _LENGTH_STREAM, self.num_texts)
            counts_per_segment = [pipe.estimate_snippets(texts[0], self.batch, lengths)]  # the action read
        else:
            counts_per_segment = [torch.full((self.batch,), n, dtype=torch.int64) for n in pieces]
        for counts in counts_per_segment:
            self.add_segment(texts, counts)
        self.model_texts.append(texts[0])
        self.num_texts += 1
        return len(counts_per_segment)

    def _model_texts(self, text: str) -> list[str]:
        if not self.options.resolve_references or self.previous_texts is None:
            return [text] * self.batch
        resolved = [resolve_side_reference(text, previous) or text for previous in self.previous_texts]
        if resolved[0] != text:
            log.info("read %r as %r (the other side of the previous text)", text, resolved[0])
        return resolved

    @torch.inference_mode()
    def add_segment(self, texts: Sequence[str], counts: torch.Tensor, tagged_texts: Sequence[str] | None = None,
                    mask_padding: bool | None = None) -> None:
        """Generate one model segment per sample, sample b from ``texts[b]`` with ``counts[b]`` snippets.

        The low-level step under :meth:`add`, for callers whose samples follow different texts
        (the evaluation generates a batch of test pairs this way). Estimated durations and text
        bookkeeping are :meth:`add`'s. ``tagged_texts`` are the texts as ``word/POS`` tokens for
        models with GloVe word features; ``mask_padding`` as in ``generate_segment``.
        """
        texts = list(texts)
        if len(texts) != self.batch or tuple(counts.shape) != (self.batch,):
            raise InputError(f"expected {self.batch} texts and snippet counts, got {len(texts)} and "
                             f"{tuple(counts.shape)}")
        # The official slerp: every segment after the first is generated one code shorter and the
        # 4-frame gap in front of it is interpolated from the frames on either side.
        first = self.num_segments == 0
        with_gap = self.options.slerp and not first
        generated_counts = counts - 1 if with_gap else counts
        model = self.pipeline.model
        seam = self.options.decodes_jointly and not first
        segment = model.generate_segment(
            texts,
            generated_counts,
            prev_texts=self.previous_texts,
            prev_codes=self.previous_codes,
            prev_lengths=self.previous_counts,
            generator=derived_generator(self.seed, _NOISE_STREAM, self.num_segments),
            temperature=self.options.temperature,
            decode=not seam,  # the seam decode below covers this segment too
            tagged_texts=tagged_texts,
            mask_padding=mask_padding,
        )
        motion, context_frames = segment.motion, 0
        if seam:
            context = self._seam_context()
            context_frames = context.shape[1] * UNIT_LENGTH
            motion = model.decode(torch.cat([context, segment.codes], dim=1),
                                  generated_counts.to(context.device) + context.shape[1])
        # De-normalised where the model ran (batched, multi-threaded): numpy per sample costs more at large batch.
        motion = self.pipeline.normalizer.denormalize_torch(motion.detach()).to("cpu", torch.float32).numpy()
        frames = (generated_counts * UNIT_LENGTH).tolist()
        for b, segments in enumerate(self.segments):
            features = motion[b, context_frames : context_frames + frames[b]]
            if context_frames:
                revised = motion[b, context_frames - PROVISIONAL_FRAMES : context_frames]
                segments[-1] = np.concatenate([segments[-1][:-PROVISIONAL_FRAMES], revised])
            if with_gap:
                gap = fill_gap(segments[-1][-1], features[0], UNIT_LENGTH, self.options.linear_slerp)
                features = np.concatenate([gap, features])
            segments.append(features)
        self.previous_texts = texts
        self.previous_codes = segment.codes
        self.previous_counts = segment.num_snippets
        self.num_segments += 1

    def _seam_context(self) -> torch.Tensor:
        """The previous segment's last codes (B, k, C), k = SEAM_CONTEXT_CODES (fewer if it is shorter)."""
        counts = self.previous_counts.to(self.previous_codes.device)
        k = min(SEAM_CONTEXT_CODES, int(counts.min()))
        index = counts[:, None] - k + torch.arange(k, device=counts.device)
        return self.previous_codes.gather(1, index[..., None].expand(-1, -1, self.previous_codes.shape[-1]))

    def __repr__(self) -> str:
        return (f"GenerationStream(batch={self.batch}, {self.options}, {self.num_texts} text(s), "
                f"{self.num_segments} segment(s))")
