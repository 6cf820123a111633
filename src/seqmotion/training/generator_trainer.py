"""Stage 2: the sequential generator on adjacent pairs, with ST2M's segmented training.

* Data: adjacent segments (A, B) of a sequential dataset (:class:`SegmentPairDataset`); a
  HumanML3D folder trains only the single-text ``t2m`` baseline (:class:`SingleSegmentDataset`).
* The autoencoder comes from ``autoencoder.safetensors`` in the same model folder: its encoder
  is frozen (the model sets ``requires_grad_(False)``), its decoder fine-tuned at ``lr × 0.1``
  (:meth:`SequentialMotionGenerator.parameter_groups`). Adam, lr 2e-4, batch 32.
* Teacher forcing: the model draws it per segment with ``config.teacher_forcing_ratio`` (0.4).
* Gradient norms are clipped to 0.5 per sub-network, as the official code clips each of its
  networks (text encoder, prior, posterior, attention, generator, decoder) separately.
* Frozen text features are computed once for every text of the train and val splits, before
  the first step, and kept in ``cache/text_features.safetensors`` in the model folder.
* **Segmented training** (paper §3.4), run from one
  :class:`~seqmotion.training.config.CurriculumConfig` (built by
  :func:`~seqmotion.training.config.curriculum_config` from the model and training configs):
  the pairs are sorted by max(len A, len B); stage S trains on the pairs of at most S snippets,
  from the start length up to 49. A stage runs sub-epochs until one of ST2M's rules ends it: its
  cap of sub-epochs, ``patience`` sub-epochs without a new minimum of the validation loss, or a
  validation loss ``rise_tolerance`` above the stage's minimum. A stage with fewer than
  ``min_stage_items`` training or validation pairs is skipped (the official code: 32).
  Validation uses the val pairs within the same limit, free running (no teacher forcing) and, by
  default, decoding the prior's z as generation does; the official validation decodes the
  posterior's z instead (``validation_latent="posterior"``). With ``curriculum=False`` a single
  stage trains on every length from the start, under the same stopping rule.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
from torch import nn

from seqmotion.data.folders import (
    DataFormat,
    SegmentText,
    SplitData,
    check_extra_data,
    check_split,
    detect_data_format,
    load_training_split,
    training_normalizer,
)
from seqmotion.data.sequential import corpus_identity
from seqmotion.errors import CheckpointError, DataFormatError, InputError
from seqmotion.fileio import check_output_location
from seqmotion.model import (
    START_TEXT,
    FrozenTextFeatureCache,
    ModelConfig,
    SequentialMotionGenerator,
    join_texts,
)
from seqmotion.modelio.checkpoint import load_json, load_weights, save_weights
from seqmotion.modelio.pretrained import AUTOENCODER_FILE, DECODER_FILE, GENERATOR_FILE, NORMALIZER_FILE
from seqmotion.representation import Normalizer
from seqmotion.training.config import CurriculumConfig, GeneratorTrainConfig, curriculum_config
from seqmotion.training.datasets import (
    PairBatch,
    SegmentPairDataset,
    SingleSegmentDataset,
    collate_pairs,
    collate_single_as_pairs,
)
from seqmotion.training.distributed import Runtime, all_reduce_mean, single_process_runtime
from seqmotion.training.loop import TrainingLoop
from seqmotion.training.run_folder import (
    StageResult,
    check_fine_tune_source,
    copy_from_source,
    folder_normalizer,
    prepare_model_folder,
    prepare_text_features,
    reset_stage_files,
    stage_record_path,
    write_stage_record,
)

log = logging.getLogger(__name__)

PairDatasetLike = SegmentPairDataset | SingleSegmentDataset

# Segmented training ------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class CurriculumState:
    """Where segmented training is: the stage, its sub-epochs and its best validation loss."""

    stage_index: int = 0
    sub_epochs: int = 0
    best_loss: float = math.inf
    epochs_since_best: int = 0
    finished: bool = False

    def limit(self, curriculum: CurriculumConfig) -> int:
        """The current stage's snippet limit."""
        return curriculum.stages[self.stage_index]

    def after_validation(self, curriculum: CurriculumConfig, val_loss: float) -> CurriculumState:
        """The state after a sub-epoch whose validation loss was ``val_loss``.

        The stage ends after its cap of sub-epochs (:meth:`CurriculumConfig.sub_epoch_cap`), after
        ``patience`` sub-epochs in a row without a new minimum, or when the loss is
        ``rise_tolerance`` or more above the stage's minimum; the next stage starts with a fresh
        minimum.
        """
        if self.finished:
            raise InputError("the curriculum has already finished")
        sub_epochs = self.sub_epochs + 1
        if val_loss < self.best_loss:
            best, since_best = val_loss, 0
        else:
            best, since_best = self.best_loss, self.epochs_since_best + 1
        stop = (sub_epochs >= curriculum.sub_epoch_cap(self.stage_index) or since_best >= curriculum.patience
                or val_loss - best >= curriculum.rise_tolerance)
        if stop:
            return self.next_stage(curriculum)
        return dataclasses.replace(self, sub_epochs=sub_epochs, best_loss=best, epochs_since_best=since_best)

    def next_stage(self, curriculum: CurriculumConfig) -> CurriculumState:
        """The first sub-epoch of the next stage (or the finished state after the last one)."""
        index = self.stage_index + 1
        if index >= len(curriculum.stages):
            return CurriculumState(stage_index=len(curriculum.stages) - 1, finished=True)
        return CurriculumState(stage_index=index)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Any, curriculum: CurriculumConfig) -> CurriculumState:
        """Rebuild a saved state; one that does not fit ``curriculum`` raises CheckpointError."""
        try:
            state = cls(stage_index=int(data["stage_index"]), sub_epochs=int(data["sub_epochs"]),
                        best_loss=float(data["best_loss"]), epochs_since_best=int(data["epochs_since_best"]),
                        finished=bool(data["finished"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"the saved curriculum state is malformed: {exc}") from exc
        if not 0 <= state.stage_index < len(curriculum.stages):
            raise CheckpointError(
                f"the saved curriculum is at stage {state.stage_index}, but this schedule has "
                f"{len(curriculum.stages)} stages; pass --no-resume to start over"
            )
        return state


# Text features -----------------------------------------------------------------------------


def text_feature_requests(config: ModelConfig, pairs: Iterable[tuple[SegmentText, SegmentText]]
                          ) -> tuple[list[str], list[str]]:
    """(sentence texts, token texts) the generator will ask the frozen encoders for, in ``config``'s mode.

    Sentence features: "start" and every A text (B's previous text) when the previous text
    initialises the hidden states. Token features: what the local encoder reads, i.e. the A
    and B texts (tagged for GloVe), or the joined "A, B" text in ``t2m_joint`` mode; with
    ``fusion_previous_words`` also "start" and the A texts untagged (B's previous words).
    """
    tagged = config.local_text_encoder == "glove"
    sentences: set[str] = set()
    tokens: set[str] = set()
    for a, b in pairs:
        if config.mode == "t2m_joint":
            tokens.add(join_texts(a.tagged, b.tagged, tagged=True) if tagged else join_texts(a.text, b.text))
        else:
            tokens.update((a.tagged, b.tagged) if tagged else (a.text, b.text))
        if config.uses_previous_text:
            sentences.add(a.text)
        if config.fusion_previous_words:
            tokens.add(a.text)  # B's previous text, read untagged
    if config.uses_previous_text:
        sentences.add(START_TEXT)
    if config.fusion_previous_words:
        tokens.add(START_TEXT)
    return sorted(sentences), sorted(tokens)


# The stage ---------------------------------------------------------------------------------


def gradient_clip_groups(model: SequentialMotionGenerator) -> list[list[nn.Parameter]]:
    """The trainable parameters of each sub-network (the VAE's prior / posterior / generator apart)."""
    modules: list[nn.Module] = []
    for name, child in model.named_children():
        modules.extend(child.children() if name == "vae" else [child])
    groups = [[p for p in m.parameters() if p.requires_grad] for m in modules]
    return [g for g in groups if g]


# Key of the running mean of the last stage's weights in the resume state (LoopState.extra).
WEIGHT_AVERAGE_KEY = "weight_average"


def train_generator(data_root: str | os.PathLike[str], run_dir: str | os.PathLike[str], model_config: ModelConfig,
                    train_config: GeneratorTrainConfig, *, runtime: Runtime | None = None, resume: bool = True,
                    tensorboard: bool = False, command: Sequence[str] | None = None,
                    text_features: FrozenTextFeatureCache | None = None,
                    extra_data: Sequence[str | os.PathLike[str]] = ()) -> StageResult:
    """Train (or resume training) the generator of the model in ``run_dir`` on ``data_root``
    (plus every ``extra_data`` folder: sequential folders add pairs, clip folders single segments
    for ``--mode t2m``).

    Needs the autoencoder stage's ``autoencoder.safetensors`` in ``run_dir``.
    """
    started = time.perf_counter()
    runtime = runtime or single_process_runtime(train_config.device)
    run = check_output_location(run_dir, "folder")  # before any data is read
    curriculum = curriculum_config(model_config, train_config)
    average_from = train_config.final_stage_average_from
    final_cap = curriculum.sub_epoch_cap(len(curriculum.stages) - 1)
    if average_from is not None and average_from > final_cap:  # before the folder is touched
        raise InputError(f"--final-stage-average-from {average_from} is beyond the last stage's "
                         f"{final_cap} sub-epochs (raise --final-stage-sub-epochs)")
    data_format = detect_data_format(data_root)
    if data_format == "humanml3d" and model_config.mode != "t2m":
        raise InputError(
            f"mode {model_config.mode!r} trains on adjacent pairs, but {data_root} is a HumanML3D folder of single "
            "segments: use a sequential-layout folder, or --mode t2m"
        )
    for split in ("train", "val"):
        check_split(data_root, split)
    extra = check_extra_data(extra_data)
    source = None if train_config.init_from is None else Path(train_config.init_from)
    # The folder's own autoencoder, fine-tuned from the source's on new data, replaces the source's.
    own_autoencoder = source is not None and _autoencoder_fine_tuned_from(run, source)
    if source is not None:  # before the folder is touched: a refused run leaves nothing behind
        kept = (NORMALIZER_FILE,) if own_autoencoder else _FINE_TUNE_SHARED
        check_fine_tune_source(source, run, needed=(GENERATOR_FILE, *_FINE_TUNE_SHARED), kept=kept)
    ae_path = run / AUTOENCODER_FILE
    if source is None and not ae_path.is_file():  # before the folder is touched
        raise CheckpointError(
            f"{ae_path} not found: train the autoencoder into this folder first (seqmotion train autoencoder "
            f"--out {run} ...)"
        )
    prepare_model_folder(run, model_config, runtime, stage="generator")
    if source is not None:  # before the folder's normaliser is read
        copy_from_source(source, run, _FINE_TUNE_SHARED, runtime)
    if (run / DECODER_FILE).is_file() and runtime.is_main:
        log.warning("%s holds a decoder refined from an earlier generator; once this stage writes a new "
                    "generator, run `seqmotion train decoder --no-resume --out %s ...` again (the pipeline "
                    "refuses the stale pair)", run, run)
    normalizer = folder_normalizer(run, lambda: training_normalizer(data_root), runtime)
    train_set, val_set, collate, text_pairs = generator_pairs(data_root, data_format, normalizer, model_config,
                                                               train_config.other_side_repeats, extra=extra)
    data_info = {"root": str(Path(data_root).resolve()), "format": data_format, "corpus": corpus_identity(data_root),
                 "extra_data": [str(e.resolve()) for e in extra],
                 "train_items": len(train_set), "val_items": len(val_set)}
    sentences, tokens = text_feature_requests(model_config, text_pairs)
    cache = prepare_text_features(model_config, run, runtime, sentences, tokens, text_features)

    torch.manual_seed(train_config.seed)
    model = SequentialMotionGenerator(model_config, cache)
    try:
        model.autoencoder.load_state_dict(_autoencoder_weights(ae_path))
    except RuntimeError as exc:
        raise CheckpointError(f"{ae_path} does not fit this model config (trained with other sizes?)") from exc
    if source is not None:  # a resumed run's own weights replace these in loop.resume()
        try:
            model.load_state_dict(load_weights(source / GENERATOR_FILE))
        except RuntimeError as exc:
            raise CheckpointError(f"the generator of {train_config.init_from} does not fit this model config "
                                  "(--init-from needs the same preset and mode)") from exc
        if own_autoencoder:
            model.autoencoder.load_state_dict(_autoencoder_weights(ae_path))
            log.info("fine-tuning the generator of %s over this folder's autoencoder, itself fine-tuned from that "
                     "model's", source)
    model.to(runtime.device)
    model.set_feature_normalizer(normalizer)
    optimizer = torch.optim.Adam(model.parameter_groups(train_config.lr, train_config.decoder_lr_scale))

    def train_step(network: nn.Module, batch: PairBatch) -> tuple[torch.Tensor, dict[str, float]]:
        output = network(batch.first, batch.second)
        return output.loss, output.losses.as_floats()

    validation_prior = model_config.validation_latent == "prior"

    def eval_step(network: nn.Module, batch: PairBatch) -> dict[str, float]:
        output = network.forward_pair(batch.first, batch.second, teacher_forcing=False, use_prior=validation_prior)
        return output.losses.as_floats()

    def save() -> None:
        save_weights(run / GENERATOR_FILE, model.state_dict())

    if not resume:
        reset_stage_files(run, "generator", runtime)
    # Data loading and text encoding, for the record (not part of the resumable training time).
    setup_s = time.perf_counter() - started
    loop = TrainingLoop(stage="generator", model=model, optimizer=optimizer, config=train_config, runtime=runtime,
                        run_dir=run, train_step=train_step, eval_step=eval_step, save_weights=save,
                        clip_groups=gradient_clip_groups(model), tensorboard=tensorboard, data_info=data_info)
    # Fine-tuning starts at the full-length stage: the source learned the short ones.
    state = CurriculumState(stage_index=len(curriculum.stages) - 1) if source is not None else CurriculumState()
    if resume and loop.resume() and "curriculum" in loop.state.extra:
        state = CurriculumState.from_dict(loop.state.extra["curriculum"], curriculum)
    write_stage_record(run, train_config, {**data_info, "curriculum_stages": list(curriculum.stages)}, runtime, None,
                       command)
    try:
        state, stop_reason, metrics = _segmented_training(loop, train_config, curriculum, state, train_set, val_set,
                                                        collate)
        loop.checkpoint()
        if average_from is not None and stop_reason == "curriculum":
            _save_weight_average(model, loop.state.extra.get(WEIGHT_AVERAGE_KEY), average_from,
                                 save if runtime.is_main else None)
    finally:
        loop.close()
    result = StageResult(stage="generator", steps=loop.state.step, epochs=loop.state.epoch,
                         wall_time_s=loop.elapsed_s, stop_reason=stop_reason, metrics=metrics,
                         weights=run / GENERATOR_FILE, model=model,
                         extra={"setup_s": round(setup_s, 2),
                                "curriculum_state": {**state.to_dict(), "best_loss": _json_float(state.best_loss)}})
    write_stage_record(run, train_config, {**data_info, "curriculum_stages": list(curriculum.stages)}, runtime,
                       result, command)
    return result


def generator_pairs(data_root: str | os.PathLike[str], data_format: DataFormat, normalizer: Normalizer,
                    config: ModelConfig, other_side_repeats: int = 1,
                    loaded: Mapping[str, SplitData] | None = None,
                    extra: Sequence[str | os.PathLike[str]] = (),
                    ) -> tuple[PairDatasetLike, PairDatasetLike, Callable[[list], PairBatch],
                               list[tuple[SegmentText, SegmentText]]]:
    """Train / val datasets of the layout, their collate function and every (A, B) caption pair.

    ``loaded`` holds splits a caller has already read (by name), so they are not read again;
    ``extra`` folders' splits are appended (their sequences stay apart: no pair spans two folders).
    """
    if data_format != "sequential" and other_side_repeats > 1:
        raise InputError("--repeat-other-side needs sequential pairs with the built-in corpus's labels")

    def build(split: str) -> PairDatasetLike:
        data = (loaded[split] if loaded and split in loaded
                else load_training_split(data_root, split, data_format, extra))
        if data_format != "sequential":
            return SingleSegmentDataset(data, normalizer, config.unit_length, config.max_segment_frames)
        # Validation keeps the data's own mix, so its loss stays comparable across runs.
        return SegmentPairDataset(data, normalizer, config.unit_length, config.max_segment_frames,
                                  other_side_repeats=other_side_repeats if split == "train" else 1)

    # One split at a time, so the raw features of one are freed before the next is read.
    train_set, val_set = build("train"), build("val")
    if isinstance(train_set, SegmentPairDataset) and isinstance(val_set, SegmentPairDataset):
        text_pairs = train_set.all_texts() + val_set.all_texts()
        collate: Callable[[list], PairBatch] = collate_pairs
    else:
        # A clip may land in either half of a batch; t2m reads no previous text.
        text_pairs = [(t, t) for t in train_set.all_texts() + val_set.all_texts()]
        collate = collate_single_as_pairs
    if len(train_set) == 0:
        raise DataFormatError(f"{data_root} has no training segment of at least {config.unit_length} frames")
    return train_set, val_set, collate, text_pairs


def _segmented_training(loop: TrainingLoop, config: GeneratorTrainConfig, curriculum: CurriculumConfig,
                        state: CurriculumState, train_set: PairDatasetLike, val_set: PairDatasetLike,
                        collate: Callable[[list], PairBatch]) -> tuple[CurriculumState, str, dict[str, float]]:
    """Sub-epochs until the curriculum, ``epochs`` or ``max_steps`` ends; (state, stop reason, last metrics)."""
    runtime = loop.runtime
    # Fewer items than ranks would leave some rank without a batch.
    minimum = runtime.world_size
    metrics: dict[str, float] = {}
    while not state.finished:
        if config.epochs is not None and loop.state.epoch >= config.epochs:
            return state, "epochs", metrics
        limit = state.limit(curriculum)
        subset = train_set.subset_up_to(limit)
        # Only an explicit stage size (the official rule) asks the validation pairs too; by
        # default a short stage validates on the whole val split (below).
        small = curriculum.min_stage_items
        if len(subset) < max(minimum, small) or (small > 1 and len(val_set.subset_up_to(limit)) < small):
            log.info("fewer than %d training or validation pairs within %d snippets; next stage",
                     max(minimum, small), limit)
            state = state.next_stage(curriculum)
            continue
        epoch = loop.train_epoch(subset, collate, max_batches=curriculum.sub_epoch_steps,
                                 description=f"generator <={limit} snippets, sub-epoch {state.sub_epochs + 1}")
        if not epoch.completed:
            return state, "max_steps", metrics
        val_subset = val_set.subset_up_to(limit)
        # Early stages can be shorter than every val pair; then the whole val split decides.
        val = loop.evaluate(val_subset if len(val_subset) >= minimum else val_set, collate)
        # Without val pairs the (all-ranks) training loss decides, so every rank takes the same turn.
        val_loss = val["val_loss"] if "val_loss" in val else all_reduce_mean(epoch.metrics["loss"], runtime)
        metrics = {**{f"train_{k}": v for k, v in epoch.metrics.items()}, **val}
        loop.log_validation(metrics, {"max_snippets": limit, "sub_epoch": state.sub_epochs + 1,
                                      "train_items": len(subset)})
        average = loop.state.extra.get(WEIGHT_AVERAGE_KEY)
        if (config.final_stage_average_from is not None and state.stage_index == len(curriculum.stages) - 1
                and state.sub_epochs + 1 >= config.final_stage_average_from):
            average = _updated_average(average, loop.model)
        state = state.after_validation(curriculum, val_loss)
        # The running mean travels in the resume state, so a killed run resumes it exactly.
        loop.finish_epoch({"curriculum": state.to_dict(),
                           **({WEIGHT_AVERAGE_KEY: average} if average is not None else {})})
    return state, "curriculum", metrics


def _updated_average(average: Mapping[str, Any] | None, model: nn.Module) -> dict[str, Any]:
    """The running mean of the floating-point weights with the model's current ones added.

    Why a mean: at a constant learning rate the full-length stage's weights wander around a
    minimum, and which attributes a single checkpoint follows changes from one sub-epoch to the
    next (claps, salutes, walking distance; docs/training.md, ninth try); their mean follows
    more of them at once (stochastic weight averaging, Izmailov et al. 2018).
    """
    current = {k: v.detach().to("cpu", copy=True) for k, v in model.state_dict().items() if v.is_floating_point()}
    if average is None:
        return {"count": 1, "weights": current}
    count = int(average["count"]) + 1
    previous = average["weights"]
    return {"count": count, "weights": {k: previous[k] + (v - previous[k]) / count for k, v in current.items()}}


def _save_weight_average(model: nn.Module, average: Mapping[str, Any] | None, average_from: int,
                         save: Callable[[], None] | None) -> None:
    """Load the running mean into ``model`` and save it as the stage's weights (``save``: None on
    the ranks that do not write files)."""
    if average is None:
        log.warning("the last curriculum stage ended before its sub-epoch %d (--final-stage-average-from): "
                    "the generator keeps its last weights", average_from)
        return
    state = model.state_dict()
    model.load_state_dict({**state, **{k: v.to(state[k].device) for k, v in average["weights"].items()}})
    if save is not None:
        save()
    log.info("saved the mean of the last stage's weights over %d sub-epochs (from sub-epoch %d)",
             int(average["count"]), average_from)


# What --init-from takes over from the source besides its generator: the generator's codes only
# mean something to the autoencoder it was trained with, and that autoencoder only to its normaliser.
_FINE_TUNE_SHARED = (AUTOENCODER_FILE, NORMALIZER_FILE)


def _autoencoder_fine_tuned_from(run: Path, source: Path) -> bool:
    """Whether ``run``'s autoencoder was trained with ``--init-from`` ``source`` (its stage record says so).

    Raises if that fine-tune has not finished: its checkpoint is a half-trained autoencoder.
    """
    record_path = stage_record_path(run, "autoencoder")
    if not (run / AUTOENCODER_FILE).is_file() or not record_path.is_file():
        return False
    record = load_json(record_path)
    init_from = record.get("train_config", {}).get("init_from")
    if init_from is None or Path(init_from).resolve() != source.resolve():
        return False
    if "stop_reason" not in record:
        raise CheckpointError(f"the autoencoder in {run} is being fine-tuned from {source} and has not finished: "
                              "run the same `seqmotion train autoencoder ... --init-from` command again to resume it")
    return True


def _autoencoder_weights(path: Path) -> dict[str, torch.Tensor]:
    weights = load_weights(path)
    if not any(k.startswith("encoder.") for k in weights):
        raise CheckpointError(f"{path} does not hold a motion autoencoder")
    return weights


def _json_float(value: float) -> float | None:
    return value if math.isfinite(value) else None
