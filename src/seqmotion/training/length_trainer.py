"""Stage 3: the text-to-length estimator (T2M's ``length_est_bigru``).

Cross-entropy between the estimator's logits and the number of 4-frame snippets of each
caption's motion, Adam, gradient-norm clip 0.5. The frozen token features come from the same
cache file as the generator's, computed once before the first step. Writes
``length.safetensors``; like the official generation, inference uses the latest weights
rather than the best validation ones.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path

import torch
from torch import nn

from seqmotion.data.folders import (
    check_extra_data,
    check_split,
    detect_data_format,
    load_training_split,
    training_normalizer,
)
from seqmotion.data.sequential import corpus_identity
from seqmotion.errors import DataFormatError
from seqmotion.fileio import check_output_location
from seqmotion.model import FrozenTextFeatureCache, LengthEstimator, ModelConfig, length_loss
from seqmotion.modelio.checkpoint import save_weights
from seqmotion.modelio.pretrained import LENGTH_FILE
from seqmotion.training.config import LengthTrainConfig
from seqmotion.training.datasets import TextLengthBatch, TextLengthDataset, collate_text_lengths
from seqmotion.training.distributed import Runtime, single_process_runtime
from seqmotion.training.loop import EpochStage, run_epoch_stage
from seqmotion.training.run_folder import StageResult, folder_normalizer, prepare_model_folder, prepare_text_features

log = logging.getLogger(__name__)

def train_length(data_root: str | os.PathLike[str], run_dir: str | os.PathLike[str], model_config: ModelConfig,
                 train_config: LengthTrainConfig, *, runtime: Runtime | None = None, resume: bool = True,
                 tensorboard: bool = False, command: Sequence[str] | None = None,
                 text_features: FrozenTextFeatureCache | None = None,
                 extra_data: Sequence[str | os.PathLike[str]] = ()) -> StageResult:
    """Train (or resume training) the length estimator of the model in ``run_dir`` on ``data_root``
    (plus every ``extra_data`` folder)."""
    started = time.perf_counter()
    runtime = runtime or single_process_runtime(train_config.device)
    run = check_output_location(run_dir, "folder")  # before any data is read
    data_format = detect_data_format(data_root)
    for split in ("train", "val"):
        check_split(data_root, split)
    extra = check_extra_data(extra_data)
    prepare_model_folder(run, model_config, runtime)
    folder_normalizer(run, lambda: training_normalizer(data_root), runtime)
    unit, frames = model_config.unit_length, model_config.max_segment_frames
    train_set = TextLengthDataset(load_training_split(data_root, "train", data_format, extra), unit, frames)
    val_set = TextLengthDataset(load_training_split(data_root, "val", data_format, extra), unit, frames)
    if len(train_set) == 0:
        raise DataFormatError(f"{data_root} has no training caption with a motion of at least {unit} frames")
    data_info = {"root": str(Path(data_root).resolve()), "format": data_format, "corpus": corpus_identity(data_root),
                 "extra_data": [str(e.resolve()) for e in extra],
                 "train_items": len(train_set), "val_items": len(val_set)}
    use_tagged = model_config.local_text_encoder == "glove"

    def local_texts(batch: TextLengthBatch) -> list[str]:
        return [t.tagged if use_tagged else t.text for t in batch.texts]

    all_texts = sorted({t.tagged if use_tagged else t.text for t, _ in (*train_set.items, *val_set.items)})
    cache = prepare_text_features(model_config, run, runtime, (), all_texts, text_features)

    torch.manual_seed(train_config.seed)
    model = LengthEstimator(model_config).to(runtime.device)
    optimizer = torch.optim.Adam(model.parameters(), lr=train_config.lr)
    device = runtime.device

    def metrics_of(network: nn.Module, batch: TextLengthBatch) -> tuple[torch.Tensor, dict[str, float]]:
        tokens, lengths = cache.token_features(local_texts(batch))
        logits = network(tokens.to(device, non_blocking=True), lengths)
        target = batch.num_snippets.to(device)
        loss = length_loss(logits, target)
        accuracy = (logits.argmax(dim=-1) == target).float().mean()
        # Mean distance in snippets between the most likely count and the truth.
        error = (logits.argmax(dim=-1) - target).abs().float().mean()
        return loss, {"loss": float(loss.detach()), "accuracy": float(accuracy), "snippet_error": float(error)}

    def eval_step(network: nn.Module, batch: TextLengthBatch) -> dict[str, float]:
        return metrics_of(network, batch)[1]

    def save() -> None:
        save_weights(run / LENGTH_FILE, model.state_dict())

    spec = EpochStage(stage="length", model=model, optimizer=optimizer, train_step=metrics_of, eval_step=eval_step,
                      save_weights=save, train_set=train_set, val_set=val_set, collate=collate_text_lengths,
                      weights=run / LENGTH_FILE, data_info=data_info)
    return run_epoch_stage(spec, train_config, runtime, run, resume=resume, tensorboard=tensorboard, command=command,
                           started=started)
