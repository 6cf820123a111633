"""Texts in, one continuous motion out: the trained model behind a small inference API.

    pipe = SequentialMotionPipeline.from_pretrained("default")
    output = pipe(["a person walks forward", "he sits down on a chair"], [4, 3], GenerationOptions(seed=0))
    output.motions[0].save_bvh("out/demo.bvh")

Generation is autoregressive over the texts, as in the paper (§3, Fig. 3): segment i is
generated from its text S_i, the previous text S_{i-1} ("start" for the first) and the
previous segment's generated snippet codes. A text longer than one model segment (196 frames)
is generated as several segments that continue the same text: their "previous text" is the
text itself and their previous codes the segment just generated. Every segment's normalised
features are de-normalised and concatenated; the joints are recovered from the whole
concatenation, so the root trajectory continues across segments (:mod:`.stream` is the engine,
:mod:`.options` what a request can choose, :mod:`.joints` the recovery).

Skeleton: the network's 263-d features do not constrain bone lengths (a recovered forearm can
stretch and shrink from frame to frame), so the recovered joints are projected onto one rigid
skeleton (:func:`~seqmotion.export.ik.project_to_skeleton`: each bone keeps its direction and
takes its length) whose branch geometry comes from the model's mean pose. Every output — the
joints array, the BVH, the MP4, the web JSON — shows that one skeleton, and the BVH reproduces
the joints. ``MotionSequence.features`` stay the network's own output.
"""

from __future__ import annotations

import itertools
import logging
import os
import time
from collections.abc import Sequence

import numpy as np
import torch

from seqmotion import skeleton
from seqmotion.devices import resolve_device
from seqmotion.errors import InputError
from seqmotion.export.ik import project_to_skeleton
from seqmotion.model import (
    PRESET_NAMES,
    LengthEstimator,
    ModelConfig,
    SequentialMotionGenerator,
    sample_num_snippets,
)
from seqmotion.model.text_cache import FrozenTextFeatureCache, build_text_feature_cache
from seqmotion.model.text_encoders import CLIP_DEFAULT_SOURCE, MiniLMEncoder
from seqmotion.modelio import pretrained
from seqmotion.modelio.weights import check_weights_fit, load_module_weights
from seqmotion.pipeline.foot_lock import lock_feet
from seqmotion.pipeline.joints import recover_joints, rest_offsets_of
from seqmotion.pipeline.motion_sequence import GenerationOutput, MotionSequence
from seqmotion.pipeline.options import GenerationOptions
from seqmotion.pipeline.quantize import QUANTIZATIONS, Quantization, cast_rollout_bf16, quantize_int8
from seqmotion.pipeline.script import (
    DEFAULT_SECONDS,
    MIN_SNIPPETS,
    ScriptItem,
    make_items,
    plan_segments,
    seconds_to_snippets,
)
from seqmotion.pipeline.session import GenerationSession
from seqmotion.pipeline.stream import GenerationStream
from seqmotion.pipeline.vocabulary import ActionVocabulary, VocabularyChecker, duration_warnings
from seqmotion.presets import MODEL_SIZE_FIELDS
from seqmotion.representation import Normalizer
from seqmotion.timeline import SegmentSpan

log = logging.getLogger(__name__)

class SequentialMotionPipeline:
    """A trained sequential text-to-motion model ready for inference (see the module docstring).

    Build it with :meth:`from_pretrained`, or from parts: a generator with text features
    attached, the normaliser its features were trained with, and optionally a length estimator.
    """

    def __init__(self, model: SequentialMotionGenerator, normalizer: Normalizer,
                 length_estimator: LengthEstimator | None = None, refined_decoder: bool = False,
                 vocabulary: ActionVocabulary | None = None) -> None:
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
                        refined_decoder: bool = True) -> SequentialMotionPipeline:
        """Load a model folder (``"default"``: the shipped model; see :mod:`seqmotion.modelio.pretrained`).

        A folder with a refined decoder (``seqmotion train decoder``; the shipped model has none)
        decodes with it; ``refined_decoder=False`` keeps the generator stage's own decoder, the
        paper's model (docs/training.md measures both).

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
        check_weights_fit(lambda: SequentialMotionGenerator(config), folder / pretrained.GENERATOR_FILE)
        generator = SequentialMotionGenerator(config)
        load_module_weights(generator, folder / pretrained.GENERATOR_FILE)
        refined = pretrained.refined_decoder_file(folder) if refined_decoder else None
        if refined is not None:
            load_module_weights(generator.autoencoder.decoder, refined)
        estimator = None
        if (folder / pretrained.LENGTH_FILE).is_file():
            check_weights_fit(lambda: LengthEstimator(config), folder / pretrained.LENGTH_FILE)
            estimator = LengthEstimator(config)
            load_module_weights(estimator, folder / pretrained.LENGTH_FILE)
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
                   vocabulary=ActionVocabulary.load(folder))

    # Generation ----------------------------------------------------------------------------

    def __call__(self, texts: Sequence[str], durations: Sequence[float | None] | None = None,
                 options: GenerationOptions | None = None) -> GenerationOutput:
        """Generate one continuous motion per sample for ``texts`` (``options``: seed, samples, ...).

        ``durations`` are seconds per text (None, or a None entry: the length estimator picks
        it, or :data:`~seqmotion.pipeline.script.DEFAULT_SECONDS` without one). Durations are
        rounded to 4-frame snippets; 1 s to 60 s per text; a text longer than 9.8 s is generated
        as several segments. The result's spans keep the given texts, also where
        ``options.resolve_references`` generated a side reference as the previous text swapped.
        """
        options = GenerationOptions.of(options).with_seed()
        items = make_items(texts, durations)
        plan = plan_segments(items, self.config.max_snippets)
        started = time.perf_counter()
        stream = self.stream(options)
        segments_per_text = [stream.add(item, pieces) for item, pieces in zip(items, plan, strict=True)]
        bounds = np.cumsum([0, *segments_per_text])
        per_sample = [[segments[a:b] for a, b in itertools.pairwise(bounds)] for segments in stream.segments]
        features = [np.concatenate(segments).astype(np.float32) for segments in stream.segments]
        joints = [self.onto_skeleton(j) for j in recover_joints(features)]
        if options.foot_lock:
            joints = [lock_feet(j, f)[0].astype(np.float32) for j, f in zip(joints, features, strict=True)]
        warnings = self.text_warnings([item.text for item in items], [item.seconds for item in items])
        motions = tuple(self._assemble(items, segments, f, j, stream, b, warnings)
                        for b, (segments, f, j) in enumerate(zip(per_sample, features, joints, strict=True)))
        log.info("generated %d sample(s), %d frames, %d segment(s) in %.2f s", options.num_samples,
                 sum(m.num_frames for m in motions), stream.num_segments, time.perf_counter() - started)
        return GenerationOutput(motions=motions, options=stream.options, warnings=warnings)

    def stream(self, options: GenerationOptions | None = None, batch: int | None = None) -> GenerationStream:
        """A fresh :class:`~seqmotion.pipeline.stream.GenerationStream` (the low-level engine).

        ``batch`` defaults to ``options.num_samples``; the evaluation sets it to its number of
        test pairs and feeds every sample its own text.
        """
        options = GenerationOptions.of(options).with_seed()
        return GenerationStream(self, options, options.num_samples if batch is None else batch)

    def session(self, options: GenerationOptions | None = None) -> GenerationSession:
        """A streaming session: feed texts one at a time with ``say`` (see :mod:`seqmotion.pipeline.session`).

        A session holds one motion: ``options.num_samples`` must be 1.
        """
        return GenerationSession(self, GenerationOptions.of(options))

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
                              fps=self.fps, seed=stream.seed, sample=sample, temperature=stream.options.temperature,
                              warnings=warnings)

    def __repr__(self) -> str:
        estimator = "with" if self.length_estimator is not None else "without"
        return (f"SequentialMotionPipeline({_preset_name(self.config)} sizes, mode={self.config.mode}, "
                f"device={self.device}, {estimator} length estimator)")


def _preset_name(config: ModelConfig) -> str:
    """The preset whose sizes ``config`` has (its switches may differ), or "custom"."""
    for name in PRESET_NAMES:
        preset = ModelConfig.preset(name)
        if all(getattr(preset, field) == getattr(config, field) for field in MODEL_SIZE_FIELDS):
            return name
    return "custom"

