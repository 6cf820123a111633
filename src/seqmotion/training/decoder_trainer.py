"""Optional stage after the generator (ours, not the paper's): refine the motion decoder alone.

The generator stage fine-tunes the decoder on its own generated codes with a per-frame (smooth) L1
loss. Nothing in that loss asks consecutive frames to agree, and a decoded pose that should
hold still flickers slightly from frame to frame. At a text boundary the corpus's real motions
come to rest, so that flicker decides the paper's transition fluency: decoding the codes of
*real* test motions already costs about as much fluency as the generated motions have
(docs/training.md), a floor that no generator training can get below.

This stage retrains only the decoder, on real motion:

* the encoder stays frozen, so every snippet code keeps its meaning and the generator, which
  produces those codes, is used unchanged;
* the windows are cut from whole sequences (all segments of a sequence joined), so many of
  them cross a text boundary, as generated motions do (the stage records the share);
* the loss is :func:`~seqmotion.model.decoder_refinement_loss`: L1 reconstruction plus
  ``lambda_velocity`` times the L1 between frame-to-frame changes;
* with ``generated_weight`` > 0 the same loss is also taken on training pairs decoded from the
  frozen generator's own codes. The generator stage tuned its decoder to those codes, and
  refining on the encoder's codes of real motion alone lost that (docs/training.md measures it).

It writes ``decoder.safetensors``, which the pipeline loads over the generator's decoder. The
file records the SHA-256 of the ``generator.safetensors`` it started from, so a generator
retrained later is never paired with a stale refinement (loading says so and how to fix it).
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.utils.data import Dataset

from seqmotion.data.folders import SplitData, check_extra_data, check_split, detect_data_format, load_training_split
from seqmotion.data.sequential import corpus_identity
from seqmotion.errors import CheckpointError, DataFormatError, InputError
from seqmotion.fileio import check_output_location
from seqmotion.model import FrozenTextFeatureCache, ModelConfig, SequentialMotionGenerator, decoder_refinement_loss
from seqmotion.modelio.checkpoint import file_sha256, load_metadata, load_weights, save_weights
from seqmotion.modelio.pretrained import (
    DECODER_FILE,
    GENERATOR_FILE,
    NORMALIZER_FILE,
    REFINED_FROM_KEY,
    load_normalizer,
)
from seqmotion.representation import Normalizer
from seqmotion.training.config import DecoderTrainConfig
from seqmotion.training.datasets import MotionStore, MotionWindowDataset, PairBatch, collate_windows
from seqmotion.training.distributed import Runtime, barrier, single_process_runtime
from seqmotion.training.generator_trainer import generator_pairs, text_feature_requests
from seqmotion.training.loop import EpochStage, run_epoch_stage
from seqmotion.training.run_folder import STATE_DIR, StageResult, prepare_model_folder, prepare_text_features

log = logging.getLogger(__name__)


def train_decoder(data_root: str | os.PathLike[str], run_dir: str | os.PathLike[str], model_config: ModelConfig,
                  train_config: DecoderTrainConfig, *, runtime: Runtime | None = None, resume: bool = True,
                  tensorboard: bool = False, command: Sequence[str] | None = None,
                  text_features: FrozenTextFeatureCache | None = None,
                  extra_data: Sequence[str | os.PathLike[str]] = ()) -> StageResult:
    """Refine (or resume refining) the decoder of the trained generator in ``run_dir`` on ``data_root``.

    ``text_features`` replaces the frozen text encoders the generated-code term reads (tests).
    """
    started = time.perf_counter()
    runtime = runtime or single_process_runtime(train_config.device)
    run = check_output_location(run_dir, "folder")  # before any data is read
    generator_file = run / GENERATOR_FILE
    if not generator_file.is_file():
        raise InputError(f"{run} has no {GENERATOR_FILE}: train the generator stage first")
    if not (run / NORMALIZER_FILE).is_file():
        raise InputError(f"{run} has no {NORMALIZER_FILE}: train the autoencoder and generator stages first")
    data_format = detect_data_format(data_root)
    for split in ("train", "val"):
        check_split(data_root, split)
    prepare_model_folder(run, model_config, runtime)
    barrier(runtime)  # under torchrun, every rank reads the generator the main rank has finished writing
    refined_from = file_sha256(generator_file)
    if resume:
        _check_resumable(run, refined_from)
    normalizer = load_normalizer(run)
    extra = check_extra_data(extra_data)
    train_data, val_data = (load_training_split(data_root, split, data_format, extra) for split in ("train", "val"))
    train_set = sequence_windows(train_data, normalizer, train_config.window)
    val_set = sequence_windows(val_data, normalizer, train_config.window)
    if len(train_set) == 0:
        raise DataFormatError(
            f"no training sequence of {data_root} is as long as the {train_config.window}-frame window")
    crossing = boundary_window_share(train_data, train_config.window)
    if crossing == 0:
        log.warning("no training window of %s crosses a text boundary (single-segment clips?): the decoder is "
                    "refined on motion it never sees a transition in", data_root)
    data_info = {"root": str(Path(data_root).resolve()), "format": data_format, "corpus": corpus_identity(data_root),
                 "extra_data": [str(e.resolve()) for e in extra], "train_windows": len(train_set),
                 "val_windows": len(val_set), "train_windows_crossing_a_boundary": round(crossing, 4),
                 "refined_from_generator_sha256": refined_from}

    pairs: tuple[Dataset, Dataset] | None = None
    pair_collate: Callable[[list], PairBatch] | None = None
    cache = None
    if train_config.generated_weight > 0:
        train_pairs, val_pairs, pair_collate, text_pairs = generator_pairs(
            data_root, data_format, normalizer, model_config, loaded={"train": train_data, "val": val_data})
        pairs = (train_pairs, val_pairs)
        sentences, tokens = text_feature_requests(model_config, text_pairs)
        cache = prepare_text_features(model_config, run, runtime, sentences, tokens, text_features)
        data_info["train_pairs"] = len(train_pairs)

    device = runtime.device
    torch.manual_seed(train_config.seed)
    generator = SequentialMotionGenerator(model_config, cache)
    _load_generator(generator, generator_file)
    root_path = (model_config.lambda_root_path if train_config.lambda_root_path is None
                 else train_config.lambda_root_path)
    model = DecoderRefiner(generator, train_config.lambda_velocity, train_config.generated_weight,
                           root_path).to(device)
    generator.set_feature_normalizer(normalizer)  # the posterior reads as it was trained (posterior_mirror_ratio)
    optimizer = torch.optim.Adam(generator.autoencoder.decoder.parameters(), lr=train_config.lr)

    def train_step(network: nn.Module, batch: RefinementBatch) -> tuple[torch.Tensor, dict[str, float]]:
        losses = network(batch.to(device))
        return losses["loss"], {k: float(v.detach()) for k, v in losses.items()}

    def eval_step(network: nn.Module, batch: RefinementBatch) -> dict[str, float]:
        return {k: float(v) for k, v in network(batch.to(device), teacher_forcing=False).items()}

    def save() -> None:
        save_weights(run / DECODER_FILE, generator.autoencoder.decoder.state_dict(),
                     metadata={REFINED_FROM_KEY: refined_from})

    train_items = RefinementItems(train_set, None if pairs is None else pairs[0])
    val_items = RefinementItems(val_set, None if pairs is None else pairs[1])
    spec = EpochStage(stage="decoder", model=model, optimizer=optimizer, train_step=train_step,
                      eval_step=eval_step, save_weights=save, train_set=train_items, val_set=val_items,
                      collate=RefinementCollate(pair_collate, train_config.pair_batch_size),
                      weights=run / DECODER_FILE, data_info=data_info)
    return run_epoch_stage(spec, train_config, runtime, run, resume=resume, tensorboard=tensorboard, command=command,
                           started=started)


class DecoderRefiner(nn.Module):
    """The frozen generator with a trainable decoder, and the stage's loss as its forward.

    One module with one forward, so DistributedDataParallel sees every use of the decoder.
    """

    def __init__(self, generator: SequentialMotionGenerator, lambda_velocity: float, generated_weight: float,
                 lambda_root_path: float) -> None:
        super().__init__()
        self.generator = generator
        self.lambda_velocity = lambda_velocity
        self.generated_weight = generated_weight
        self.lambda_root_path = lambda_root_path
        generator.requires_grad_(False)
        generator.autoencoder.decoder.requires_grad_(True)

    def forward(self, batch: RefinementBatch, teacher_forcing: bool | None = None) -> dict[str, torch.Tensor]:
        """The loss terms; ``teacher_forcing`` as in the generator stage (None: drawn per segment)."""
        # The encoder's input dropout stays on in training, as in the autoencoder stage: the
        # decoder then also learns to decode codes that are a little off, as generated ones are.
        real = decoder_refinement_loss(batch.windows, self.generator.autoencoder(batch.windows).reconstruction,
                                       self.lambda_velocity, lambda_root_path=self.lambda_root_path)
        losses = {"loss": real.total, "real_reconstruction": real.reconstruction, "real_velocity": real.velocity,
                  "real_root_path": real.root_path}
        if batch.pairs is not None and self.generated_weight > 0:
            # The generator's own codes for real pairs (posterior z, teacher forcing as it was
            # trained): what the decoder meets at inference, unlike the encoder's codes above.
            output = self.generator(batch.pairs.first, batch.pairs.second, teacher_forcing=teacher_forcing)
            segments = [(output.first, batch.pairs.first)]
            if output.second is not None:
                segments.append((output.second, batch.pairs.second))
            unit = self.generator.config.unit_length
            terms = [decoder_refinement_loss(target.motion.to(segment.motion), segment.motion, self.lambda_velocity,
                                             segment.num_snippets * unit, self.lambda_root_path)
                     for segment, target in segments]
            generated = sum(term.total for term in terms) / len(terms)
            losses["loss"] = real.total + self.generated_weight * generated
            losses["generated_total"] = generated
        return losses


@dataclasses.dataclass(frozen=True)
class RefinementBatch:
    windows: torch.Tensor  # (B, window, 263) normalised real motion
    pairs: PairBatch | None  # training pairs for the generated-code term (the generator moves them)

    def __len__(self) -> int:
        return len(self.windows)

    def to(self, device: torch.device) -> RefinementBatch:
        return RefinementBatch(self.windows.to(device, non_blocking=True), self.pairs)


class RefinementItems(Dataset):
    """Window i, and (when pairs are given) a reader of the training pair that goes with it.

    The pair of window i is a fixed function of i, so both follow the loop's seeded window
    order, and a resumed run sees the same pairs. The pair is only a reader: a batch uses the
    pairs of its first ``pair_batch_size`` items and the collate reads just those.
    """

    def __init__(self, windows: MotionWindowDataset, pairs: Dataset | None) -> None:
        self.windows = windows
        self.pairs = pairs

    def __len__(self) -> int:
        return len(self.windows)

    def __getitem__(self, index: int) -> tuple[torch.Tensor, Callable[[], Any] | None]:
        if self.pairs is None:
            return self.windows[index], None
        return self.windows[index], functools.partial(self.pairs.__getitem__, (index * _PAIR_STRIDE) % len(self.pairs))


_PAIR_STRIDE = 7919  # a prime: the windows of one sequence, consecutive indices, get unrelated pairs


class RefinementCollate:
    """Stack the windows; read and collate the pairs of the first ``pair_batch_size`` items only."""

    def __init__(self, pair_collate: Callable[[list], PairBatch] | None, pair_batch_size: int) -> None:
        self.pair_collate = pair_collate
        self.pair_batch_size = pair_batch_size

    def __call__(self, items: Sequence[tuple[torch.Tensor, Callable[[], Any] | None]]) -> RefinementBatch:
        windows = collate_windows([window for window, _ in items])
        pairs = [read() for _, read in items[: self.pair_batch_size] if read is not None]
        return RefinementBatch(windows, self.pair_collate(pairs) if pairs and self.pair_collate else None)


def _load_generator(generator: SequentialMotionGenerator, generator_file: Path) -> None:
    try:
        generator.load_state_dict(load_weights(generator_file))
    except RuntimeError as exc:
        raise CheckpointError(f"{generator_file} does not fit its model_config.json: {exc}") from exc


def sequence_windows(data: SplitData, normalizer: Normalizer, window: int) -> MotionWindowDataset:
    """Every ``window``-frame window of every whole sequence (its segments joined), normalised."""
    sequences = [np.concatenate([data.motions[i] for i in members]) for members in data.sequences]
    return MotionWindowDataset(MotionStore.build(sequences, normalizer), window)


def boundary_window_share(data: SplitData, window: int) -> float:
    """The share of :func:`sequence_windows`' windows that hold both frames of some text boundary."""
    crossing = total = 0
    for members in data.sequences:
        lengths = [len(data.motions[i]) for i in members]
        starts = max(sum(lengths) - window + 1, 0)
        holds = np.zeros(starts, dtype=bool)
        for boundary in np.cumsum(lengths)[:-1]:  # frames boundary-1 and boundary
            holds[max(boundary - window + 1, 0): max(min(boundary, starts), 0)] = True
        crossing += int(holds.sum())
        total += starts
    return crossing / total if total else 0.0


def _check_resumable(run: Path, refined_from: str) -> None:
    """Refuse to resume a refinement unless it provably refines the folder's current generator.

    The resume state carries the decoder weights but not the generator they came from; the
    weights file beside it does (every checkpoint writes both). Without that file, e.g. after a
    user deleted a stale one, nothing tells, and resuming could stamp an old refinement with the
    new generator's hash.
    """
    state, weights = run / STATE_DIR / "decoder_latest.pt", run / DECODER_FILE
    if not state.is_file():
        return
    if not weights.is_file() or load_metadata(weights).get(REFINED_FROM_KEY) != refined_from:
        raise InputError(f"{run} holds a decoder refinement's resume state that may come from another "
                         f"{GENERATOR_FILE} (the generator was retrained, or {DECODER_FILE} was removed); "
                         "run again with --no-resume")
