"""Optional stage after the generator (ours, not the paper's): refine the motion decoder alone.

The generator stage fine-tunes the decoder on its own generated codes with a per-frame L1
loss. Nothing in that loss asks consecutive frames to agree, and a decoded pose that should
hold still flickers slightly from frame to frame. At a text boundary the corpus's real motions
come to rest, so that flicker decides the paper's transition fluency: the shipped generator's
decoder, given the codes of *real* test motions, scored 1.9x the real motions' fluency, the
same as the generated motions (docs/training.md). No generator training could get below that.

This stage retrains only the decoder, on real motion:

* the encoder stays frozen, so every snippet code keeps its meaning and the generator, which
  produces those codes, is used unchanged;
* the windows are cut from whole sequences (all segments of a sequence joined), so many of
  them cross a text boundary, as generated motions do (45% of the built-in corpus's 48-frame
  windows; the stage records the share);
* the loss is :func:`~seqmotion.model.decoder_refinement_loss`: L1 reconstruction plus
  ``lambda_velocity`` times the L1 between frame-to-frame changes.

It writes ``decoder.safetensors``, which the pipeline loads over the generator's decoder. The
file records the SHA-256 of the ``generator.safetensors`` it started from, so a generator
retrained later is never paired with a stale refinement (loading says so and how to fix it).
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import nn

from seqmotion.errors import CheckpointError, DataFormatError, InputError
from seqmotion.model import ModelConfig, MotionAutoencoder, decoder_refinement_loss
from seqmotion.pretrained import (
    DECODER_FILE,
    GENERATOR_FILE,
    NORMALIZER_FILE,
    REFINED_FROM_KEY,
    load_normalizer,
)
from seqmotion.representation import Normalizer
from seqmotion.training.checkpoint import file_sha256, load_metadata, load_weights, save_weights
from seqmotion.training.config import DecoderTrainConfig
from seqmotion.training.datasets import (
    MotionStore,
    MotionWindowDataset,
    SplitData,
    check_split,
    collate_windows,
    detect_data_format,
    load_split,
)
from seqmotion.training.distributed import Runtime
from seqmotion.training.loop import (
    STATE_DIR,
    EpochStage,
    StageResult,
    barrier,
    prepare_model_folder,
    run_epoch_stage,
    single_process_runtime,
)

log = logging.getLogger(__name__)

_AUTOENCODER_PREFIX = "autoencoder."  # the autoencoder's tensors inside the generator's state dict


def train_decoder(data_root: str | os.PathLike[str], run_dir: str | os.PathLike[str], model_config: ModelConfig,
                  train_config: DecoderTrainConfig, *, runtime: Runtime | None = None, resume: bool = True,
                  tensorboard: bool = False, command: Sequence[str] | None = None) -> StageResult:
    """Refine (or resume refining) the decoder of the trained generator in ``run_dir`` on ``data_root``."""
    started = time.perf_counter()
    runtime = runtime or single_process_runtime(train_config.device)
    run = Path(run_dir)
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
    train_data, val_data = (load_split(data_root, split, data_format) for split in ("train", "val"))
    train_set = sequence_windows(train_data, normalizer, train_config.window)
    val_set = sequence_windows(val_data, normalizer, train_config.window)
    if len(train_set) == 0:
        raise DataFormatError(
            f"no training sequence of {data_root} is as long as the {train_config.window}-frame window")
    crossing = boundary_window_share(train_data, train_config.window)
    if crossing == 0:
        log.warning("no training window of %s crosses a text boundary (single-segment clips?): the decoder is "
                    "refined on motion it never sees a transition in", data_root)
    data_info = {"root": str(Path(data_root).resolve()), "format": data_format, "train_windows": len(train_set),
                 "val_windows": len(val_set), "train_windows_crossing_a_boundary": round(crossing, 4),
                 "refined_from_generator_sha256": refined_from}

    device = runtime.device
    torch.manual_seed(train_config.seed)
    model = generator_autoencoder(generator_file, model_config).to(device)
    model.encoder.requires_grad_(False)
    optimizer = torch.optim.Adam(model.decoder.parameters(), lr=train_config.lr)

    def train_step(network: nn.Module, batch: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
        # The encoder's input dropout stays on in training, as in the autoencoder stage: the
        # decoder then also learns to decode codes that are a little off, as generated ones are.
        features = batch.to(device, non_blocking=True)
        losses = decoder_refinement_loss(features, network(features).reconstruction, train_config.lambda_velocity)
        return losses.total, {"loss": float(losses.total.detach()), **losses.as_floats()}

    def eval_step(network: nn.Module, batch: torch.Tensor) -> dict[str, float]:
        return train_step(network, batch)[1]

    def save() -> None:
        save_weights(run / DECODER_FILE, model.decoder.state_dict(), metadata={REFINED_FROM_KEY: refined_from})

    spec = EpochStage(stage="decoder", model=model, optimizer=optimizer, train_step=train_step,
                      eval_step=eval_step, save_weights=save, train_set=train_set, val_set=val_set,
                      collate=collate_windows, weights=run / DECODER_FILE, data_info=data_info)
    return run_epoch_stage(spec, train_config, runtime, run, resume=resume, tensorboard=tensorboard, command=command,
                           started=started)


def generator_autoencoder(generator_file: Path, model_config: ModelConfig) -> MotionAutoencoder:
    """The autoencoder inside a trained generator checkpoint (its frozen encoder, its fine-tuned decoder)."""
    tensors = {name[len(_AUTOENCODER_PREFIX):]: value for name, value in load_weights(generator_file).items()
               if name.startswith(_AUTOENCODER_PREFIX)}
    model = MotionAutoencoder(model_config)
    try:
        model.load_state_dict(tensors)
    except RuntimeError as exc:
        raise CheckpointError(f"{generator_file} does not hold an autoencoder of its model_config.json: {exc}") from exc
    return model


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
