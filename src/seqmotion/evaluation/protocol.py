"""The paper's evaluation protocol on adjacent test pairs, with every metric as mean ± 95% CI.

A test item is an adjacent pair of segments (A, B) of the test split, cropped to 4-frame
multiples with the boundary intact (ST2M's ``mul_data_size=2``). A model generates A
from its text after "start", then B from its text after A's text and A's generated codes; the
evaluator embeds the joined motion and the joined text. T2M-Joint generates the pair as one
motion from "A, B"; T2M generates B without looking at A.

Every replication regenerates all pairs with a new seed and reshuffles the R-precision batches
(the official protocol); a metric is then reported as the mean over the replications ± 1.96 ·
std / √R (:func:`~seqmotion.evaluation.metrics.confidence_interval`). The real motions get the
same treatment, with T2M's random crop (one snippet dropped from the outer end of A or B now and
then) standing in for regeneration, so their FID against the fixed reference crop is small but
not zero, as in the paper's "Real motions" rows.

Metrics (lower is better unless marked ↑): R-precision top-1/2/3 ↑ in batches of 32, FID,
MultiModal distance, Diversity (→ real), MultiModality ↑, Transition Fluency (paper Eq. 7 on
normalised features), Peak Jerk (→ real) and Area Under Jerk over a window centred on the
boundary, foot-skating ratio, and, on data with structured labels (the built-in corpus), the
context accuracy of B: right final body state when it depends on A, right hand for "the other
hand".
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import torch

from seqmotion.data import load_sequential
from seqmotion.data.folders import crop_pair
from seqmotion.data.labels import SegmentLabel
from seqmotion.errors import InputError
from seqmotion.evaluation.context import ContextResult, check_sequence
from seqmotion.evaluation.evaluator import TextMotionEvaluator
from seqmotion.evaluation.metrics import (
    Estimate,
    area_under_jerk,
    confidence_interval,
    diversity,
    fid,
    foot_skating_ratio,
    multimodality,
    peak_jerk,
    r_precision,
    transition_jerk_curve,
)
from seqmotion.evaluation.transitions import transition_fluency
from seqmotion.evaluation.word_features import WordFeatures, pair_tagged_text
from seqmotion.model import SequentialMotionGenerator
from seqmotion.pipeline import GenerationOptions, SequentialMotionPipeline
from seqmotion.representation import Normalizer, features_to_joints

log = logging.getLogger(__name__)

UNIT_LENGTH = 4
MAX_SEGMENT_FRAMES = 196
# How the paper's protocol generates: every segment decoded on its own, sampled as trained.
PAPER_OPTIONS = GenerationOptions(decoding="segment")

METRICS: tuple[tuple[str, str], ...] = (
    ("top1", "R-prec. top-1 ↑"), ("top2", "top-2 ↑"), ("top3", "top-3 ↑"), ("fid", "FID ↓"),
    ("mm_dist", "MM-Dist ↓"), ("diversity", "Diversity →"), ("multimodality", "MModality ↑"),
    ("transition", "Transition ↓"), ("peak_jerk", "PJ →"), ("auj", "AUJ ↓"), ("skating", "Skating ↓"),
    ("context", "Context ↑"),
)
"""(key, column title) of every metric, in table order; → means closer to the real motions is better."""


@dataclasses.dataclass(frozen=True)
class ProtocolConfig:
    """How many replications and samples each metric uses (defaults: the official protocol)."""

    replications: int = 20
    batch_size: int = 32  # R-precision batch: 1 match + 31 distractors
    diversity_times: int = 300
    mm_texts: int = 100
    mm_repeats: int = 30
    mm_times: int = 10
    jerk_window: int = 30  # frames centred on the boundary (FlowMDM's window for Babel's 30 fps-ish clips)
    generation_batch: int = 128
    seed: int = 0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name != "seed" and (not isinstance(value, int) or value < 1):
                raise InputError(f"{field.name} must be a positive integer, got {value!r}")
        if self.mm_times > self.mm_repeats:
            raise InputError(f"mm_times ({self.mm_times}) cannot exceed mm_repeats ({self.mm_repeats})")


@dataclasses.dataclass(frozen=True)
class TestPair:
    """One adjacent pair of the test split, cropped; features are raw (not normalised)."""

    name: str
    text_a: str
    text_b: str
    tagged: str  # the evaluator's text: A's tokens then B's
    tagged_a: str  # A's and B's own word/POS tokens (what a GloVe-reading generator reads)
    tagged_b: str
    features_a: np.ndarray
    features_b: np.ndarray
    labels: tuple[SegmentLabel, SegmentLabel] | None

    @property
    def snippets(self) -> tuple[int, int]:
        return len(self.features_a) // UNIT_LENGTH, len(self.features_b) // UNIT_LENGTH


def load_test_pairs(root: str, split: str = "test", min_pairs: int = 32,
                    official_text_crop: bool = False) -> list[TestPair]:
    """Every adjacent pair of ``split`` of a sequential dataset (the built-in corpus, BABEL-TEACH, STDM).

    The evaluator's text is A's tokens then B's, each cropped to 20; ``official_text_crop``
    crops the joined tokens to 40 instead, as the official evaluation does.
    """
    samples = load_sequential(root, split)
    pairs = []
    for sample in samples:
        for k in range(sample.num_segments - 1):
            a, b = sample.segments[k], sample.segments[k + 1]
            crop_a, crop_b = crop_pair(a.length, b.length, UNIT_LENGTH, MAX_SEGMENT_FRAMES)
            if crop_a.stop - crop_a.start < UNIT_LENGTH or crop_b.stop - crop_b.start < UNIT_LENGTH:
                continue
            labels = None
            if a.label is not None and b.label is not None:
                labels = (SegmentLabel.from_json(a.label), SegmentLabel.from_json(b.label))
            tagged_a = " ".join(a.caption.tokens) or a.caption.text
            tagged_b = " ".join(b.caption.tokens) or b.caption.text
            tagged = pair_tagged_text(tagged_a, tagged_b, crop="joined" if official_text_crop else "each")
            pairs.append(TestPair(f"{sample.name}:{k}", a.caption.text, b.caption.text, tagged, tagged_a, tagged_b,
                                  np.asarray(a.features[crop_a]), np.asarray(b.features[crop_b]), labels))
    if len(pairs) < min_pairs:
        raise InputError(f"split {split!r} of {root} has {len(pairs)} adjacent pairs; the protocol needs at least "
                         f"{min_pairs} (one R-precision batch)")
    return pairs


# Motion sources: the real pairs and a model ------------------------------------------------

PairMotions = list[tuple[np.ndarray, int]]
"""Raw (frames, 263) features of each joined pair with the frame where B starts."""


def real_pair_motions(pairs: Sequence[TestPair], rng: np.random.Generator | None = None) -> PairMotions:
    """The real joined pairs; with ``rng``, T2M's random crop (one snippet off A's start or B's end, p = 1/3 each)."""
    out = []
    for pair in pairs:
        a, b = pair.features_a, pair.features_b
        if rng is not None:
            if len(a) > 2 * UNIT_LENGTH and rng.random() < 1 / 3:
                a = a[UNIT_LENGTH:]
            if len(b) > 2 * UNIT_LENGTH and rng.random() < 1 / 3:
                b = b[:-UNIT_LENGTH]
        out.append((np.concatenate([a, b]), len(a)))
    return out


class ModelPairSource:
    """Generates the test pairs with a trained model (see the module docstring for each mode)."""

    def __init__(self, pipeline: SequentialMotionPipeline, options: GenerationOptions = PAPER_OPTIONS,
                 batch: int = 128, batch_of_one: bool = False) -> None:
        """``options``' seed is ignored: :meth:`generate` takes each replication's."""
        self.pipeline = pipeline
        self.model: SequentialMotionGenerator = pipeline.model
        self.options = options
        # The official evaluation generates one pair at a time, so no text ever meets another's
        # padding; masked attention over a batch gives exactly those outputs, also for a model
        # whose attention is unmasked (attention_padding_mask=False).
        self.mask_padding = True if batch_of_one else None
        self.batch = batch

    def generate(self, pairs: Sequence[TestPair], seed: int) -> PairMotions:
        out: PairMotions = []
        for index, start in enumerate(range(0, len(pairs), self.batch)):
            chunk = pairs[start : start + self.batch]
            out += self._generate_batch(chunk, seed * 100_003 + index)
        return out

    def _generate_batch(self, pairs: Sequence[TestPair], seed: int) -> PairMotions:
        counts_a = torch.tensor([p.snippets[0] for p in pairs], dtype=torch.int64)
        counts_b = torch.tensor([p.snippets[1] for p in pairs], dtype=torch.int64)
        if self.model.config.mode == "t2m_joint":
            return self._generate_joint(pairs, counts_a, counts_b, seed)
        stream = self.pipeline.stream(self.options.replace(seed=seed), batch=len(pairs))
        stream.add_segment([p.text_a for p in pairs], counts_a, [p.tagged_a for p in pairs], self.mask_padding)
        stream.add_segment([p.text_b for p in pairs], counts_b, [p.tagged_b for p in pairs], self.mask_padding)
        return [(np.concatenate(segments), len(segments[0])) for segments in stream.segments]

    def _generate_joint(self, pairs: Sequence[TestPair], counts_a: torch.Tensor, counts_b: torch.Tensor,
                        seed: int) -> PairMotions:
        # T2M-Joint: one motion for the comma-joined texts; "B starts" is where A's length ends.
        with torch.inference_mode():
            segment = self.model.generate_segment([p.text_b for p in pairs], counts_a + counts_b,
                                                  prev_texts=[p.text_a for p in pairs],
                                                  generator=torch.Generator().manual_seed(seed),
                                                  temperature=self.options.temperature)
            motion = self.pipeline.normalizer.denormalize_torch(segment.motion).to("cpu", torch.float32).numpy()
        frames = ((counts_a + counts_b) * UNIT_LENGTH).tolist()
        return [(motion[b, : frames[b]], int(counts_a[b]) * UNIT_LENGTH) for b in range(len(pairs))]


# Embeddings --------------------------------------------------------------------------------


class EvaluatorEmbedder:
    """The evaluator with its normaliser and word features, embedding texts and joined motions."""

    def __init__(self, evaluator: TextMotionEvaluator, normalizer: Normalizer, word_features: WordFeatures,
                 batch: int = 64) -> None:
        self.evaluator = evaluator.eval()
        self.normalizer = normalizer
        self.word_features = word_features
        self.batch = batch

    @torch.inference_mode()
    def texts(self, tagged: Sequence[str]) -> np.ndarray:
        out = []
        for start in range(0, len(tagged), self.batch):
            words, pos, lengths = self.word_features.encode(list(tagged[start : start + self.batch]),
                                                            self.evaluator.config.max_words)
            out.append(self.evaluator.embed_texts(words, pos, lengths).numpy())
        return np.concatenate(out).astype(np.float64)

    @torch.inference_mode()
    def motions(self, motions: Sequence[np.ndarray]) -> np.ndarray:
        limit = 2 * MAX_SEGMENT_FRAMES
        out = []
        for start in range(0, len(motions), self.batch):
            part = motions[start : start + self.batch]
            chunk = [self.normalizer.normalize(m[:limit]).astype(np.float32) for m in part]
            lengths = torch.tensor([len(m) // UNIT_LENGTH * UNIT_LENGTH for m in chunk], dtype=torch.int64)
            padded = torch.nn.utils.rnn.pad_sequence([torch.from_numpy(m) for m in chunk], batch_first=True)
            out.append(self.evaluator.embed_motions(padded, lengths).numpy())
        return np.concatenate(out).astype(np.float64)


# The protocol ------------------------------------------------------------------------------


@dataclasses.dataclass
class _Reference:
    """What every row is compared with: the real pairs' embeddings and jerk level."""

    text_embeddings: np.ndarray
    motion_embeddings: np.ndarray
    jerk: float


MotionGenerator = Callable[[Sequence[TestPair], int], PairMotions]
"""(pairs, seed) -> generated pair motions: a model, or the real motions themselves."""


class Protocol:
    """Runs :class:`ProtocolConfig`'s replications for one motion source at a time."""

    def __init__(self, pairs: Sequence[TestPair], embedder: EvaluatorEmbedder, data_normalizer: Normalizer,
                 config: ProtocolConfig | None = None) -> None:
        self.pairs = list(pairs)
        self.embedder = embedder
        self.data_normalizer = data_normalizer
        self.config = config or ProtocolConfig()
        if len(self.pairs) < self.config.batch_size:
            raise InputError(f"{len(self.pairs)} test pairs are fewer than one R-precision batch of "
                             f"{self.config.batch_size}")
        self.has_labels = all(p.labels is not None for p in self.pairs)
        real = real_pair_motions(self.pairs)
        # AUJ's reference level: the real motions' mean jerk over the same windows around their
        # boundaries (FlowMDM uses one constant per dataset). The built-in corpus changes texts
        # near rest, so its overall mean jerk would make the real motions score worst.
        real_curve = transition_jerk_curve([features_to_joints(m) for m, _ in real], [[b] for _, b in real],
                                           self.config.jerk_window)
        self.reference = _Reference(
            text_embeddings=embedder.texts([p.tagged for p in self.pairs]),
            motion_embeddings=embedder.motions([m for m, _ in real]),
            jerk=float(real_curve.mean()),
        )

    def evaluate_real(self) -> dict[str, Estimate]:
        """The "Real motions" row."""
        return self.evaluate(lambda pairs, seed: real_pair_motions(pairs, np.random.default_rng(seed)),
                             multimodal=False)

    def evaluate(self, generate: MotionGenerator, multimodal: bool = True,
                 progress: Callable[[int], None] | None = None) -> dict[str, Estimate]:
        """Every metric over the replications, for the motions ``generate`` makes."""
        per_replication: dict[str, list[float]] = {}
        for r in range(self.config.replications):
            values = self._replication(generate, r, multimodal)
            for key, value in values.items():
                per_replication.setdefault(key, []).append(value)
            if progress is not None:
                progress(r)
        return {key: confidence_interval(values) for key, values in per_replication.items()}

    def _replication(self, generate: MotionGenerator, r: int, multimodal: bool) -> dict[str, float]:
        cfg = self.config
        rng = np.random.default_rng([cfg.seed, r])
        seed = cfg.seed * 1_000 + r
        motions = generate(self.pairs, seed)
        embeddings = self.embedder.motions([m for m, _ in motions])
        order = rng.permutation(len(self.pairs))
        matching = r_precision(self.reference.text_embeddings[order], embeddings[order], cfg.batch_size)
        values = {
            "top1": matching.top_k[0], "top2": matching.top_k[1], "top3": matching.top_k[2],
            "mm_dist": matching.matching_score,
            "fid": fid(embeddings, self.reference.motion_embeddings),
            "diversity": diversity(embeddings, min(cfg.diversity_times, len(embeddings)), rng),
        }
        values.update(self._motion_quality(motions))
        if multimodal:
            values["multimodality"] = self._multimodality(generate, rng, seed)
        return values

    def _motion_quality(self, motions: PairMotions) -> dict[str, float]:
        joints = [features_to_joints(m) for m, _ in motions]
        fluency = [transition_fluency(m, [0, b], self.data_normalizer)[0] for m, b in motions]
        curve = transition_jerk_curve(joints, [[b] for _, b in motions], self.config.jerk_window)
        values = {
            "transition": float(np.mean(fluency)),
            "peak_jerk": peak_jerk(curve),
            "auj": area_under_jerk(curve, self.reference.jerk),
            "skating": float(np.mean([foot_skating_ratio(j) for j in joints])),
        }
        if self.has_labels:
            context = ContextResult()
            for pair, j, (_, b) in zip(self.pairs, joints, motions, strict=True):
                context += check_sequence(j, [0, b], pair.labels)
            values["context"] = context.accuracy
        return values

    def _multimodality(self, generate: MotionGenerator, rng: np.random.Generator, seed: int) -> float:
        cfg = self.config
        count = min(cfg.mm_texts, len(self.pairs))
        chosen = [self.pairs[i] for i in rng.choice(len(self.pairs), count, replace=False)]
        repeated = [pair for _ in range(cfg.mm_repeats) for pair in chosen]
        motions = generate(repeated, seed + 7_919)
        embeddings = self.embedder.motions([m for m, _ in motions])
        grouped = embeddings.reshape(cfg.mm_repeats, count, -1).transpose(1, 0, 2)
        return multimodality(grouped, cfg.mm_times, rng)


# Tables ------------------------------------------------------------------------------------


def format_table(rows: Mapping[str, Mapping[str, Estimate]], digits: int = 3,
                 omit: Mapping[str, Sequence[str]] | None = None) -> str:
    """A Markdown table, one row per method, one column per metric any row has ("—" where absent)."""
    keys = [(key, title) for key, title in METRICS if any(key in row for row in rows.values())]
    lines = ["| Method | " + " | ".join(title for _, title in keys) + " |",
             "|---|" + "---|" * len(keys)]
    for name, row in rows.items():
        skipped = set((omit or {}).get(name, ()))
        cells = []
        for key, _ in keys:
            estimate = row.get(key)
            if estimate is None or key in skipped or math.isnan(estimate.mean):
                cells.append("—")
            else:
                cells.append(estimate.format(digits))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def estimates_to_json(row: Mapping[str, Estimate]) -> dict[str, dict[str, float]]:
    """A row as plain JSON: metric -> {mean, ci95, replications}."""
    return {key: {"mean": e.mean, "ci95": e.half_width, "replications": e.num_replications} for key, e in row.items()}
