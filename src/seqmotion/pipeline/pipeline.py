"""Texts in, one continuous motion out: the trained model behind a small inference API.

    pipe = SequentialMotionPipeline.from_pretrained("default")
    motion = pipe(["a person walks forward", "he sits down on a chair"], durations=[4, 3], seed=0)
    motion.save_bvh("out/demo.bvh")

Generation is autoregressive over the texts, as in the paper (§3, Fig. 3): segment i is
generated from its text S_i, the previous text S_{i-1} ("start" for the first) and the
previous segment's generated snippet codes. A text longer than one model segment (196 frames)
is generated as several segments that continue the same text: their "previous text" is the
text itself and their previous codes the segment just generated. Every segment's normalised
features are de-normalised and concatenated; the joints are recovered from the whole
concatenation, so the root trajectory continues across segments.

Skeleton: the network's 263-d features do not constrain bone lengths (a recovered forearm can
stretch and shrink from frame to frame), so the recovered joints are projected onto one rigid
skeleton (:func:`~seqmotion.export.ik.project_to_skeleton`: each bone keeps its direction and
takes its length) whose branch geometry comes from the model's mean pose. Every output — the
joints array, the BVH, the MP4, the web JSON — shows that one skeleton, and the BVH reproduces
the joints. ``MotionSequence.features`` stay the network's own output.

Randomness: every segment draws its latent noise from its own generator, seeded from
``(seed, segment index)``, and every estimated duration from ``(seed, text index)``. A result
therefore depends only on the seed and on what came before it, which is why a streaming
session (:mod:`seqmotion.pipeline.session`) reproduces the one-shot call exactly. Samples of a
``num_samples`` call are generated as one batch; the batch shares these generators, so a
result is reproduced by the same seed *and* the same ``num_samples``.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import os
import secrets
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import torch
from torch import nn

from seqmotion import pretrained, skeleton
from seqmotion.errors import CheckpointError, InputError
from seqmotion.export.ik import fit_rest_offsets, project_to_skeleton, tpose_offsets
from seqmotion.model import (
    PRESET_NAMES,
    LengthEstimator,
    ModelConfig,
    SequentialMotionGenerator,
    check_temperature,
    sample_num_snippets,
)
from seqmotion.model.text import CLIP_DEFAULT_SOURCE, FrozenTextFeatureCache, MiniLMEncoder, build_text_feature_cache
from seqmotion.pipeline.foot_lock import lock_feet
from seqmotion.pipeline.motion_sequence import MotionSequence
from seqmotion.pipeline.references import resolve_side_reference
from seqmotion.pipeline.script import (
    DEFAULT_SECONDS,
    MIN_SNIPPETS,
    UNIT_LENGTH,
    ScriptItem,
    make_items,
    plan_segments,
    seconds_to_snippets,
)
from seqmotion.pipeline.slerp import fill_gap
from seqmotion.pipeline.vocabulary import ActionVocabulary, VocabularyChecker, duration_warnings
from seqmotion.representation import Normalizer, features_to_joints, features_to_joints_torch
from seqmotion.timeline import SegmentSpan
from seqmotion.training.checkpoint import load_weights

if TYPE_CHECKING:
    from seqmotion.pipeline.session import GenerationSession

log = logging.getLogger(__name__)

Quantization = Literal["int8", "bf16"]
QUANTIZATIONS: tuple[str, ...] = ("int8", "bf16")
# One batch holds every sample of a request; beyond this the memory of long scripts explodes.
MAX_NUM_SAMPLES = 256
MAX_SEED = 2**63 - 1

# The pipeline samples the prior as trained, as the paper does. Lower temperatures smooth the
# transitions but cost realism and variety (docs/generation.md: on the shipped model 0.8 takes
# transition fluency from 1.39x to 1.30x real motion, and FID from 0.53 to 0.72).
DEFAULT_TEMPERATURE = 1.0

# Tags that keep the noise and the length draws on separate random streams.
_NOISE_STREAM = 0
_LENGTH_STREAM = 1


def resolve_seed(seed: int | None) -> int:
    """``seed`` checked (an int in [0, 2**63)), or a fresh random seed for None (recorded in the result)."""
    if seed is None:
        return secrets.randbits(63)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise InputError(f"seed must be an integer or None, got {seed!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise InputError(f"seed must be in [0, {MAX_SEED}], got {seed}")
    return int(seed)


def derived_generator(seed: int, stream: int, index: int) -> torch.Generator:
    """A CPU generator for draw ``index`` of random stream ``stream`` under ``seed`` (independent streams)."""
    state = np.random.SeedSequence([seed, stream, index]).generate_state(1, dtype=np.uint64)
    return torch.Generator().manual_seed(int(state[0]))


def resolve_device(device: str | torch.device) -> torch.device:
    """``"auto"`` -> CUDA when available, else CPU; anything else must name an available device."""
    if str(device) == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        resolved = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise InputError(f"unknown device {device!r}; use 'auto', 'cpu' or 'cuda'") from exc
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise InputError(f"device {device!r} was asked for but CUDA is not available here; use 'cpu' or 'auto'")
    if resolved.type not in ("cpu", "cuda"):
        raise InputError(f"device {device!r} is not supported; use 'auto', 'cpu' or 'cuda'")
    return resolved


def quantize_int8(model: SequentialMotionGenerator) -> None:
    """Int8 dynamic quantisation (CPU) of the temporal VAE, the per-step networks, in place.

    Its Linear and GRUCell layers then read int8 weights and quantise activations on the fly;
    the 4-frame step loop is where generation spends its time. The rest stays float32: the
    text encoders and the motion decoder run once per segment; the generator reads its device
    and dtype from the fusion attention's query weight, which a quantised Linear no longer has
    as a tensor; and ``nn.TransformerEncoderLayer``'s fast-path check reads ``linear1.weight``
    as a tensor too, so the transition module fails outright with quantised feed-forward layers.
    """
    with warnings.catch_warnings():
        # torch 2.x marks the eager quantisation API as deprecated in favour of torchao, which is
        # not a dependency; the API still works, so keep its warnings out of the user's console.
        warnings.filterwarnings("ignore", message=r".*torch\.ao\.quantization is deprecated.*")
        warnings.filterwarnings("ignore", message=r".*quantize_per_tensor.*deprecated.*")
        torch.ao.quantization.quantize_dynamic(model.vae, {nn.Linear, nn.GRUCell}, dtype=torch.qint8, inplace=True)


def cast_rollout_bf16(model: SequentialMotionGenerator) -> None:
    """bfloat16 weights for everything but the motion autoencoder, in place.

    On CPUs with AMX or AVX-512 BF16 (and on GPUs) the per-step networks then run their matrix
    products in bfloat16, about 3x faster batched than float32 here; the autoencoder stays
    float32, so the codes are decoded (and the motion written) at full precision.
    """
    for name, child in model.named_children():
        if name != "autoencoder":
            child.to(torch.bfloat16)


def _check_weights_fit(build: Callable[[], nn.Module], path: os.PathLike[str] | str) -> None:
    """Compare the shapes ``build()`` would make with those the safetensors header of ``path``
    declares, before anything is allocated: the module is built on the meta device and the file's
    tensors are not read. A config whose sizes do not match its weights (a typo, a tampered
    file asking for a 10^9-wide layer) is refused here instead of after a huge allocation."""
    from safetensors import SafetensorError, safe_open

    with torch.device("meta"):
        expected = {key: tuple(value.shape) for key, value in build().state_dict().items()}
    if not Path(path).is_file():
        raise CheckpointError(f"weights file not found: {path}")
    try:
        with safe_open(str(path), framework="pt") as handle:
            declared = {key: tuple(handle.get_slice(key).get_shape()) for key in handle.keys()}  # noqa: SIM118
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"cannot read {path} as safetensors: {exc}") from exc
    _check_same_keys(expected, declared, path)
    for key, shape in expected.items():
        if declared[key] != shape:
            raise CheckpointError(f"{path}: {key} has shape {declared[key]} but model_config.json needs {shape}")


def _check_same_keys(expected: Mapping[str, object], found: Mapping[str, object], path: os.PathLike[str] | str) -> None:
    missing = sorted(set(expected) - set(found))
    unexpected = sorted(set(found) - set(expected))
    if missing or unexpected:
        parts = []
        if missing:
            parts.append(f"missing {len(missing)} tensor(s) such as {missing[0]!r}")
        if unexpected:
            parts.append(f"{len(unexpected)} unexpected tensor(s) such as {unexpected[0]!r}")
        raise CheckpointError(f"{path} does not match its model_config.json: {', '.join(parts)}")


def _load_module_weights(module: nn.Module, path: os.PathLike[str] | str) -> None:
    """Load the safetensors file ``path`` into ``module``, naming what does not fit."""
    tensors = load_weights(path)
    expected = module.state_dict()
    _check_same_keys(expected, tensors, path)
    for key, value in expected.items():
        if tuple(tensors[key].shape) != tuple(value.shape):
            raise CheckpointError(
                f"{path}: {key} has shape {tuple(tensors[key].shape)} but model_config.json needs {tuple(value.shape)}"
            )
    module.load_state_dict(tensors)


# Joint decoding: the decoder's two stride-2 transposed convolutions make the last 4 frames (one
# snippet) of a segment depend on the code after it, and a segment's frames depend on at most the
# 2 codes before them. So the next segment is decoded after the previous one's last 2 codes, and
# the previous segment's last 4 frames are replaced by that decode (exactly what decoding all
# codes as one sequence gives).
SEAM_CONTEXT_CODES = 2
PROVISIONAL_FRAMES = UNIT_LENGTH


@dataclasses.dataclass(repr=False)
class GenerationStream:
    """Where a batch of motions stands after everything generated so far; :meth:`add` continues it.

    The one-shot call and the streaming session both drive one of these, so they do exactly
    the same computation. Obtain it from :meth:`SequentialMotionPipeline.stream`.

    ``segments[b]`` holds sample b's de-normalised segments (frames, 263) in order. With
    ``joint_decoding`` (the default, and not with ``slerp``), the snippet codes are decoded as
    one sequence across text boundaries: the last :data:`PROVISIONAL_FRAMES` frames of the latest
    segment are replaced when the next segment is added, the rest never changes. Without it,
    every segment is decoded on its own, as the official code does; the decoder then sees zero
    padding on both sides of every boundary, which shows as a jump there.
    """

    pipeline: SequentialMotionPipeline
    batch: int
    seed: int
    slerp: bool
    joint_decoding: bool = True
    temperature: float = DEFAULT_TEMPERATURE  # scale of the prior's sampling noise (see generate_segment)
    resolve_references: bool = True  # read "now the other hand" as the explicit text (see .references)
    linear_slerp: bool = False  # the official Slerp: every dim linear, rotations included (see .slerp)
    previous_texts: list[str] | None = None  # one per sample, as the model read them
    previous_codes: torch.Tensor | None = None  # (B, N, C) codes of the last generated segment
    previous_counts: torch.Tensor | None = None  # (B,) how many of them are real
    segments: list[list[np.ndarray]] = dataclasses.field(default_factory=list)
    model_texts: list[str] = dataclasses.field(default_factory=list)  # per added text, what sample 0's model read
    num_texts: int = 0
    num_segments: int = 0

    def __post_init__(self) -> None:
        self.temperature = check_temperature(self.temperature)
        self.segments = [[] for _ in range(self.batch)]

    @property
    def provisional_frames(self) -> int:
        """How many frames at the end of the motion the next :meth:`add` may still change."""
        return PROVISIONAL_FRAMES if self._decodes_jointly and self.num_segments > 0 else 0

    @property
    def _decodes_jointly(self) -> bool:
        return self.joint_decoding and not self.slerp

    def add(self, item: ScriptItem, pieces: tuple[int, ...] | None) -> int:
        """Generate ``item`` as segments of ``pieces`` snippets (None: estimated, one segment).

        Appends the new segments to :attr:`segments` and returns how many there are. With
        :attr:`resolve_references`, a pure side reference is generated as the previous text with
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
        if not self.resolve_references or self.previous_texts is None:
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
        with_gap = self.slerp and not first
        generated_counts = counts - 1 if with_gap else counts
        model = self.pipeline.model
        seam = self._decodes_jointly and not first
        segment = model.generate_segment(
            texts,
            generated_counts,
            prev_texts=self.previous_texts,
            prev_codes=self.previous_codes,
            prev_lengths=self.previous_counts,
            generator=derived_generator(self.seed, _NOISE_STREAM, self.num_segments),
            temperature=self.temperature,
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
                gap = fill_gap(segments[-1][-1], features[0], UNIT_LENGTH, self.linear_slerp)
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
        return (f"GenerationStream(batch={self.batch}, seed={self.seed}, slerp={self.slerp}, "
                f"joint_decoding={self.joint_decoding}, temperature={self.temperature:g}, "
                f"resolve_references={self.resolve_references}, {self.num_texts} text(s), "
                f"{self.num_segments} segment(s))")


class SequentialMotionPipeline:
    """A trained sequential text-to-motion model ready for inference (see the module docstring).

    Build it with :meth:`from_pretrained`, or from parts: a generator with text features
    attached, the normaliser its features were trained with, and optionally a length estimator.
    """

    def __init__(self, model: SequentialMotionGenerator, normalizer: Normalizer,
                 length_estimator: LengthEstimator | None = None, refined_decoder: bool = False,
                 vocabulary: ActionVocabulary | None = None, foot_lock: bool = True) -> None:
        if model.text_features is None:
            raise InputError("the generator has no text features attached (attach_text_features)")
        self.model = model.eval()
        self.normalizer = normalizer
        self.length_estimator = None if length_estimator is None else length_estimator.eval()
        # Whether the decoder is a refinement (seqmotion train decoder), not the generator stage's own.
        self.refined_decoder = bool(refined_decoder)
        self.config: ModelConfig = model.config
        self.device = model.autoencoder.encoder.conv1.weight.device
        self.fps = skeleton.FPS
        # The one rigid skeleton every output of this model is projected onto (module docstring).
        self.rest_offsets = rest_offsets_of(normalizer)
        # Hold planted feet still using the predicted foot contacts (pipeline.foot_lock).
        self.foot_lock = bool(foot_lock)
        # The unknown-text check (pipeline.vocabulary) is calibrated on MiniLM sentence features,
        # so it runs only for models whose global text encoder is that MiniLM.
        self.vocabulary = vocabulary
        self._logged_warnings: set[str] = set()
        self._vocabulary_checker = None
        if vocabulary is not None and self.config.global_text_encoder == "minilm":
            features = model.text_features
            self._vocabulary_checker = VocabularyChecker(
                vocabulary, lambda texts: features.sentence_features(texts).numpy(), encoder=MiniLMEncoder.identifier)

    @classmethod
    def from_pretrained(cls, model: str | os.PathLike[str] = pretrained.DEFAULT_NAME, device: str = "auto",
                        quantize: Quantization | None = None, text_features: FrozenTextFeatureCache | None = None,
                        clip_source: str | os.PathLike[str] = CLIP_DEFAULT_SOURCE,
                        glove_dir: str | os.PathLike[str] | None = None,
                        refined_decoder: bool = True, foot_lock: bool = True) -> SequentialMotionPipeline:
        """Load a model folder (``"default"``: the shipped model; see :mod:`seqmotion.pretrained`).

        A folder with a refined decoder (``seqmotion train decoder``; the shipped model has none)
        decodes with it; ``refined_decoder=False`` keeps the generator stage's own decoder, the
        paper's model (docs/training.md measures both). ``foot_lock=False`` leaves planted feet
        as generated instead of holding them still (:mod:`seqmotion.pipeline.foot_lock`).

        ``device`` is ``"auto"`` (CUDA if available), ``"cpu"`` or ``"cuda[:i]"``.
        ``quantize="int8"`` applies int8 dynamic quantisation (CPU only); ``"bf16"`` runs
        the generator's rollout in bfloat16 (:func:`cast_rollout_bf16`). ``text_features``
        replaces the frozen text encoders the config names (by default the bundled MiniLM,
        loaded offline); ``clip_source`` / ``glove_dir`` locate the optional ones.
        A missing or mismatched file raises :class:`~seqmotion.errors.CheckpointError`.
        """
        started = time.perf_counter()
        if quantize is not None and quantize not in QUANTIZATIONS:
            raise InputError(f"quantize must be one of {', '.join(QUANTIZATIONS)} or None, got {quantize!r}")
        target = resolve_device(device)
        if quantize == "int8" and target.type != "cpu":
            raise InputError("int8 dynamic quantisation runs on the CPU only; use device='cpu'")
        folder = pretrained.resolve_model_dir(model)
        config = ModelConfig.load(folder / pretrained.MODEL_CONFIG_FILE)
        normalizer = pretrained.load_normalizer(folder)
        _check_weights_fit(lambda: SequentialMotionGenerator(config), folder / pretrained.GENERATOR_FILE)
        generator = SequentialMotionGenerator(config)
        _load_module_weights(generator, folder / pretrained.GENERATOR_FILE)
        refined = pretrained.refined_decoder_file(folder) if refined_decoder else None
        if refined is not None:
            _load_module_weights(generator.autoencoder.decoder, refined)
        estimator = None
        if (folder / pretrained.LENGTH_FILE).is_file():
            _check_weights_fit(lambda: LengthEstimator(config), folder / pretrained.LENGTH_FILE)
            estimator = LengthEstimator(config)
            _load_module_weights(estimator, folder / pretrained.LENGTH_FILE)
        if text_features is None:
            text_features = build_text_feature_cache(config, device=target, clip_source=clip_source,
                                                     glove_dir=glove_dir)
        generator.attach_text_features(text_features)
        generator.to(target).eval()
        if estimator is not None:
            estimator.to(target).eval()
        if quantize == "int8":
            quantize_int8(generator)
        elif quantize == "bf16":
            cast_rollout_bf16(generator)
        log.info("loaded %s (%s preset sizes, mode %s) on %s%s in %.1f s", folder, _preset_name(config), config.mode,
                 target, f" with {quantize} weights" if quantize else "", time.perf_counter() - started)
        return cls(generator, normalizer, estimator, refined_decoder=refined is not None,
                   vocabulary=ActionVocabulary.load(folder), foot_lock=foot_lock)

    # Generation ----------------------------------------------------------------------------

    def __call__(self, texts: Sequence[str], durations: Sequence[float | None] | None = None, seed: int | None = 0,
                 num_samples: int = 1, slerp: bool = False, joint_decoding: bool = True,
                 temperature: float = DEFAULT_TEMPERATURE,
                 resolve_references: bool = True) -> MotionSequence | list[MotionSequence]:
        """Generate one continuous motion for ``texts`` (a MotionSequence; a list of them when ``num_samples > 1``).

        ``durations`` are seconds per text (None, or a None entry: the length estimator picks
        it, or :data:`~seqmotion.pipeline.script.DEFAULT_SECONDS` without one). Durations are
        rounded to 4-frame snippets; 1 s to 60 s per text; a text longer than 9.8 s is generated
        as several segments. ``seed`` None draws a fresh seed (recorded in the result).
        ``slerp=True`` applies the official Slerp post-processing at every segment boundary.
        ``joint_decoding=False`` decodes every segment on its own as the official code does,
        instead of decoding the snippet codes as one sequence (see :class:`GenerationStream`).
        ``temperature`` scales the latent sampling noise: 1 (the default) samples as trained, as
        the paper does; lower values give smoother transitions and less variety, 0 the prior's
        mean (measured in docs/generation.md).
        ``resolve_references`` (default on) generates a text that only asks for the other side
        ("now with the other hand") as the previous text with its sides swapped
        (:mod:`seqmotion.pipeline.references`); the result's spans keep the given texts.
        """
        motions = self.generate(texts, durations, seed=seed, num_samples=num_samples, slerp=slerp,
                                joint_decoding=joint_decoding, temperature=temperature,
                                resolve_references=resolve_references)
        return motions[0] if num_samples == 1 else motions

    def generate(self, texts: Sequence[str], durations: Sequence[float | None] | None = None, seed: int | None = 0,
                 num_samples: int = 1, slerp: bool = False, joint_decoding: bool = True,
                 temperature: float = DEFAULT_TEMPERATURE, resolve_references: bool = True) -> list[MotionSequence]:
        """Like calling the pipeline, but always returns a list (one MotionSequence per sample)."""
        items = make_items(texts, durations)
        plan = plan_segments(items, self.config.max_snippets)
        if isinstance(num_samples, bool) or not isinstance(num_samples, int) or not 1 <= num_samples <= MAX_NUM_SAMPLES:
            raise InputError(f"num_samples must be an integer in [1, {MAX_NUM_SAMPLES}], got {num_samples!r}")
        started = time.perf_counter()
        stream = self.stream(num_samples, seed, slerp, joint_decoding, temperature, resolve_references)
        segments_per_text = [stream.add(item, pieces) for item, pieces in zip(items, plan, strict=True)]
        bounds = np.cumsum([0, *segments_per_text])
        per_sample = [[segments[a:b] for a, b in itertools.pairwise(bounds)] for segments in stream.segments]
        features = [np.concatenate(segments).astype(np.float32) for segments in stream.segments]
        joints = [self.onto_skeleton(j) for j in recover_joints(features)]
        if self.foot_lock:
            joints = [lock_feet(j, f)[0].astype(np.float32) for j, f in zip(joints, features, strict=True)]
        warnings = self.text_warnings([item.text for item in items], [item.seconds for item in items])
        motions = [self._assemble(items, segments, f, j, stream, b, warnings)
                   for b, (segments, f, j) in enumerate(zip(per_sample, features, joints, strict=True))]
        log.info("generated %d sample(s), %d frames, %d segment(s) in %.2f s", num_samples,
                 sum(m.num_frames for m in motions), stream.num_segments, time.perf_counter() - started)
        return motions

    def stream(self, batch: int = 1, seed: int | None = 0, slerp: bool = False, joint_decoding: bool = True,
               temperature: float = DEFAULT_TEMPERATURE, resolve_references: bool = True,
               linear_slerp: bool = False) -> GenerationStream:
        """A fresh :class:`GenerationStream` of ``batch`` motions (the low-level engine).

        ``linear_slerp`` makes ``slerp`` the official one, every dim interpolated linearly.
        """
        return GenerationStream(self, batch, resolve_seed(seed), bool(slerp), bool(joint_decoding), temperature,
                                bool(resolve_references), bool(linear_slerp))

    def session(self, seed: int | None = 0, slerp: bool = False, joint_decoding: bool = True,
                temperature: float = DEFAULT_TEMPERATURE, resolve_references: bool = True) -> GenerationSession:
        """A streaming session: feed texts one at a time with ``say`` (see :mod:`seqmotion.pipeline.session`)."""
        from seqmotion.pipeline.session import GenerationSession

        return GenerationSession(self, seed=seed, slerp=slerp, joint_decoding=joint_decoding, temperature=temperature,
                                 resolve_references=resolve_references)

    def estimate_snippets(self, text: str, batch: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """Snippet counts (batch,) for ``text`` from the length estimator, at least 1 s each.

        Without an estimator every sample gets :data:`~seqmotion.pipeline.script.DEFAULT_SECONDS`.
        """
        if self.length_estimator is None:
            return torch.full((batch,), seconds_to_snippets(DEFAULT_SECONDS), dtype=torch.int64)
        tokens, lengths = self.model.text_features.token_features([text])
        with torch.inference_mode():
            logits = self.length_estimator(tokens.to(self.device), lengths)
        return sample_num_snippets(logits.expand(batch, -1), min_snippets=MIN_SNIPPETS, generator=generator).cpu()

    def text_warnings(self, texts: Sequence[str], seconds: Sequence[float | None]) -> tuple[str, ...]:
        """Warnings about the script: unknown texts (see :mod:`.vocabulary`) and ``#`` durations
        that look like frame counts. Each distinct warning is also logged, once per pipeline."""
        warnings = duration_warnings(texts, seconds)
        if self._vocabulary_checker is not None:
            unique = list(dict.fromkeys(texts))
            warnings += [w for m in self._vocabulary_checker.match(unique) if (w := m.warning()) is not None]
        for warning in warnings:
            if warning not in self._logged_warnings:  # the result carries every one; the log says each once
                self._logged_warnings.add(warning)
                log.warning("%s", warning)
        return tuple(warnings)

    def onto_skeleton(self, joints: np.ndarray) -> np.ndarray:
        """Recovered joints (T, 22, 3) projected onto this model's rigid skeleton, float32."""
        try:
            return project_to_skeleton(np.asarray(joints, dtype=np.float64), self.rest_offsets).astype(np.float32)
        except InputError:
            # Coincident joints (an untrained network) leave a bone without a direction.
            log.warning("generated joints have zero-length bones; returned without the skeleton projection")
            return np.asarray(joints, dtype=np.float32)

    def _assemble(self, items: Sequence[ScriptItem], segments_per_text: list[list[np.ndarray]], features: np.ndarray,
                  joints: np.ndarray, stream: GenerationStream, sample: int,
                  warnings: tuple[str, ...] = ()) -> MotionSequence:
        spans, chunks, start = [], [], 0
        for item, pieces in zip(items, segments_per_text, strict=True):
            text_start = start
            for piece in pieces:
                chunks.append(SegmentSpan(item.text, start, start + len(piece)))
                start += len(piece)
            spans.append(SegmentSpan(item.text, text_start, start))
        return MotionSequence(features=features, joints=joints, spans=tuple(spans), chunks=tuple(chunks),
                              fps=self.fps, seed=stream.seed, sample=sample, temperature=stream.temperature,
                              warnings=warnings)

    def __repr__(self) -> str:
        estimator = "with" if self.length_estimator is not None else "without"
        return (f"SequentialMotionPipeline({_preset_name(self.config)} sizes, mode={self.config.mode}, "
                f"device={self.device}, {estimator} length estimator)")


def rest_offsets_of(normalizer: Normalizer) -> np.ndarray:
    """Rest offsets (22, 3) of the skeleton fitted to the dataset's mean pose (the normaliser's mean)."""
    mean_pose = features_to_joints(np.asarray(normalizer.mean, dtype=np.float64)[None], method="ric")
    try:
        return fit_rest_offsets(mean_pose)
    except InputError:
        # A mean pose with coincident joints (a normaliser that is not a dataset's statistics)
        # has no branch geometry to fit: use the T-pose's.
        log.debug("the normaliser's mean pose is degenerate; projecting onto the T-pose skeleton")
        return tpose_offsets()


def recover_joints(features: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Joints (T_b, 22, 3) float32 of each whole motion (T_b, 263), recovered with ``ric`` in batches.

    ``features_to_joints_torch`` in float64 is the numpy recovery's maths, batched (one numpy call
    per sample costs more than the generation itself for small models at large batch). Motions
    are zero-padded to the longest, which changes nothing before each one's end because the root
    integration only looks back; groups keep the padded block near ``_RECOVERY_BLOCK`` values.
    """
    longest = max(len(f) for f in features)
    group = max(1, _RECOVERY_BLOCK // (longest * features[0].shape[-1]))
    joints: list[np.ndarray] = []
    for first in range(0, len(features), group):
        members = features[first:first + group]
        padded = np.zeros((len(members), longest, members[0].shape[-1]))
        for b, f in enumerate(members):
            padded[b, : len(f)] = f
        recovered = features_to_joints_torch(torch.from_numpy(padded), method="ric").numpy().astype(np.float32)
        joints += [recovered[b, : len(f)] for b, f in enumerate(members)]
    return joints


_RECOVERY_BLOCK = 2**25  # float64 values (256 MB) per batched joint recovery


def _preset_name(config: ModelConfig) -> str:
    """The preset whose sizes ``config`` has (its switches may differ), or "custom"."""
    for name in PRESET_NAMES:
        preset = ModelConfig.preset(name)
        if all(getattr(preset, field) == getattr(config, field) for field in _SIZE_FIELDS):
            return name
    return "custom"


_SIZE_FIELDS = ("ae_hidden_dim", "code_dim", "text_hidden_dim", "att_dim", "hidden_dim", "latent_dim",
                "trans_layers", "trans_heads", "trans_ff_dim", "length_hidden_dim")
