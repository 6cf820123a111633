"""Stage 1: the motion autoencoder on fixed windows (T2M's ``Decomp_SP001_SM001_H512``).

Every ``window``-frame window of every training motion (24 frames in the official recipe),
L1 reconstruction + 0.001 · sparsity + 0.001 · smoothness (+ our root path term when the model
config's ``lambda_root_path`` or the stage's own ``lambda_root_path`` is set, from the stage's
``root_path_from_step`` on, at ``root_path_lr``), Adam at 1e-4, no gradient clipping. Writes
``autoencoder.safetensors`` (and, the first time, ``model_config.json`` and
``normalizer.safetensors``) into the model folder.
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
    DataFormat,
    check_extra_data,
    check_split,
    detect_data_format,
    load_training_split,
    training_normalizer,
)
from seqmotion.data.sequential import corpus_identity
from seqmotion.errors import CheckpointError, DataFormatError
from seqmotion.fileio import check_output_location
from seqmotion.model import AutoencoderLosses, ModelConfig, MotionAutoencoder, autoencoder_loss
from seqmotion.modelio.checkpoint import load_weights, save_weights
from seqmotion.modelio.pretrained import AUTOENCODER_FILE, GENERATOR_FILE, NORMALIZER_FILE
from seqmotion.representation import Normalizer
from seqmotion.training.config import AutoencoderTrainConfig
from seqmotion.training.datasets import MotionStore, MotionWindowDataset, collate_windows
from seqmotion.training.distributed import Runtime, single_process_runtime
from seqmotion.training.loop import EpochStage, run_epoch_stage
from seqmotion.training.run_folder import (
    StageResult,
    check_fine_tune_source,
    copy_from_source,
    folder_normalizer,
    prepare_model_folder,
)

log = logging.getLogger(__name__)


def train_autoencoder(data_root: str | os.PathLike[str], run_dir: str | os.PathLike[str], model_config: ModelConfig,
                      train_config: AutoencoderTrainConfig, *, runtime: Runtime | None = None, resume: bool = True,
                      tensorboard: bool = False, command: Sequence[str] | None = None,
                      extra_data: Sequence[str | os.PathLike[str]] = ()) -> StageResult:
    """Train (or resume training) the autoencoder of the model in ``run_dir`` on ``data_root``
    (plus the clips of every ``extra_data`` folder)."""
    started = time.perf_counter()
    runtime = runtime or single_process_runtime(train_config.device)
    run = check_output_location(run_dir, "folder")  # before any data is read
    data_format = detect_data_format(data_root)
    for split in ("train", "val"):
        check_split(data_root, split)
    extra = check_extra_data(extra_data)
    source = None if train_config.init_from is None else Path(train_config.init_from)
    if source is not None:  # before the folder is touched: a refused run leaves nothing behind
        check_fine_tune_source(source, run, needed=(AUTOENCODER_FILE, NORMALIZER_FILE), kept=(NORMALIZER_FILE,))
    prepare_model_folder(run, model_config, runtime)
    if source is not None:  # the source's codes mean something only under its normaliser
        copy_from_source(source, run, (NORMALIZER_FILE,), runtime)
    normalizer = folder_normalizer(run, lambda: training_normalizer(data_root), runtime)
    train_set = _windows(data_root, "train", data_format, normalizer, train_config.window, extra)
    val_set = _windows(data_root, "val", data_format, normalizer, train_config.window, extra)
    if len(train_set) == 0:
        raise DataFormatError(f"no training motion of {data_root} is as long as the {train_config.window}-frame window")
    data_info = {"root": str(Path(data_root).resolve()), "format": data_format, "corpus": corpus_identity(data_root),
                 "train_windows": len(train_set), "val_windows": len(val_set),
                 "extra_data": [str(e.resolve()) for e in extra]}

    torch.manual_seed(train_config.seed)
    model = MotionAutoencoder(model_config)
    if source is not None:  # a resumed run's own weights replace these
        try:
            model.load_state_dict(_source_autoencoder(source))
        except RuntimeError as exc:
            raise CheckpointError(f"the autoencoder of {source} does not fit this model config "
                                  "(--init-from needs the same preset)") from exc
    model.to(runtime.device)
    optimizer = torch.optim.Adam(model.parameters(), lr=train_config.lr)
    device = runtime.device

    # Validation always weighs the root path term as the end of the run does, so the logged
    # validation losses compare across the step where a late term starts counting.
    final_root_path = train_config.root_path_weight(model_config.lambda_root_path, train_config.root_path_from_step)
    root_path_weight = train_config.root_path_weight(model_config.lambda_root_path, step=0)

    def schedule(step: int) -> None:
        nonlocal root_path_weight
        root_path_weight = train_config.root_path_weight(model_config.lambda_root_path, step)
        for group in optimizer.param_groups:
            group["lr"] = train_config.lr_at(step)

    def losses_of(network: nn.Module, batch: torch.Tensor, weight: float) -> AutoencoderLosses:
        features = batch.to(device, non_blocking=True)
        return autoencoder_loss(features, network(features), model_config.ae_lambda_sparsity,
                                model_config.ae_lambda_smooth, weight)

    def train_step(network: nn.Module, batch: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
        losses = losses_of(network, batch, root_path_weight)
        return losses.total, {"loss": float(losses.total.detach()), **losses.as_floats()}

    def eval_step(network: nn.Module, batch: torch.Tensor) -> dict[str, float]:
        losses = losses_of(network, batch, final_root_path)
        return {"loss": float(losses.total), **losses.as_floats()}

    def save() -> None:
        save_weights(run / AUTOENCODER_FILE, model.state_dict())

    spec = EpochStage(stage="autoencoder", model=model, optimizer=optimizer, train_step=train_step,
                      eval_step=eval_step, save_weights=save, train_set=train_set, val_set=val_set,
                      collate=collate_windows, weights=run / AUTOENCODER_FILE, data_info=data_info,
                      before_step=schedule)
    return run_epoch_stage(spec, train_config, runtime, run, resume=resume, tensorboard=tensorboard, command=command,
                           started=started)


def _source_autoencoder(source: Path) -> dict[str, torch.Tensor]:
    """The autoencoder ``source`` generates with: its generator's copy (whose decoder the generator
    stage fine-tuned; the encoder is the same), else the autoencoder stage's own weights."""
    if (source / GENERATOR_FILE).is_file():
        prefix = "autoencoder."
        weights = {k[len(prefix):]: v for k, v in load_weights(source / GENERATOR_FILE).items() if k.startswith(prefix)}
        if weights:
            return weights
    return load_weights(source / AUTOENCODER_FILE)


def _windows(root: str | os.PathLike[str], split: str, data_format: DataFormat, normalizer: Normalizer,
             window: int, extra: Sequence[Path] = ()) -> MotionWindowDataset:
    data = load_training_split(root, split, data_format, extra)
    return MotionWindowDataset(MotionStore.build(data.motions, normalizer), window)
