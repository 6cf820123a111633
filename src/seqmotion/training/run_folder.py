"""The model folder a run trains into: its config, normaliser, text cache, resume state and records.

Every stage of a model writes into one folder (:mod:`seqmotion.modelio.pretrained` names its
files). The first stage writes ``model_config.json`` and later ones refuse a folder holding
another config; the first stage's normaliser wins, so every stage reads features normalised
the same way; the frozen text features are cached in ``cache/``; each stage records how it was
trained in ``train_<stage>.json``.
"""

from __future__ import annotations

import dataclasses
import filecmp
import logging
import shlex
import shutil
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
from torch import nn

from seqmotion import __version__
from seqmotion.errors import CheckpointError, InputError
from seqmotion.fileio import atomic_path
from seqmotion.model.config import AUTOENCODER_FIELDS, ModelConfig
from seqmotion.model.text_cache import FrozenTextFeatureCache, build_text_feature_cache
from seqmotion.modelio.checkpoint import load_json, save_json
from seqmotion.modelio.pretrained import (
    AUTOENCODER_FILE,
    DECODER_FILE,
    GENERATOR_FILE,
    LENGTH_FILE,
    MODEL_CONFIG_FILE,
    NORMALIZER_FILE,
    load_normalizer,
    save_normalizer,
)
from seqmotion.representation import Normalizer
from seqmotion.training.config import StageTrainConfig
from seqmotion.training.distributed import Runtime, barrier

log = logging.getLogger(__name__)

STATE_DIR = "state"


LOG_DIR = "logs"


CACHE_DIR = "cache"


TEXT_CACHE_FILE = "text_features.safetensors"


def changed_fields(saved: ModelConfig, requested: ModelConfig) -> list[str]:
    """The names of the fields that differ, sorted."""
    a, b = saved.to_dict(), requested.to_dict()
    return [k for k in sorted(a) if a[k] != b[k]]


def config_differences(saved: ModelConfig, requested: ModelConfig) -> list[str]:
    """``field: saved -> requested`` for every field that differs."""
    a, b = saved.to_dict(), requested.to_dict()
    return [f"{k}: {a[k]!r} -> {b[k]!r}" for k in changed_fields(saved, requested)]


def prepare_model_folder(run_dir: Path, model_config: ModelConfig, runtime: Runtime,
                         stage: str | None = None) -> None:
    """Write ``model_config.json``, or check that the folder's one is ``model_config``.

    A folder that holds a model trained with another config is refused (an InputError naming
    the fields that differ), since its stages would not fit together. One exception: the
    ``generator`` stage of a folder that holds only a trained autoencoder may change the fields
    the autoencoder never read (its recipe, e.g. ``--posterior-mirror``), and rewrites the file.
    """
    path = run_dir / MODEL_CONFIG_FILE
    if path.is_file():
        saved = ModelConfig.load(path)
        differences = config_differences(saved, model_config)
        if (differences and stage == "generator" and _holds_only_the_autoencoder(run_dir)
                and not _autoencoder_read_fields(run_dir).intersection(changed_fields(saved, model_config))):
            log.info("%s: the generator stage sets %s", run_dir, "; ".join(differences))
            if runtime.is_main:
                model_config.save(path)
            barrier(runtime)
            return
        if differences:
            raise InputError(
                f"{run_dir} holds a model trained with another config ({'; '.join(differences)}); "
                "use a new --out or the same --preset, --mode and ablation options as before"
            )
        return
    if runtime.is_main:
        run_dir.mkdir(parents=True, exist_ok=True)
        model_config.save(path)


def _autoencoder_read_fields(run_dir: Path) -> frozenset[str]:
    """The model config fields the folder's autoencoder was trained with.

    An autoencoder stage that set its own root path weight (``train_autoencoder.json``) never
    read the model's ``lambda_root_path``, so the generator may still choose that one.
    """
    record_path = stage_record_path(run_dir, "autoencoder")
    if record_path.is_file():
        try:
            own_weight = load_json(record_path).get("train_config", {}).get("lambda_root_path")
        except (CheckpointError, AttributeError):
            own_weight = None  # an unreadable record protects every field
        if own_weight is not None:
            return AUTOENCODER_FIELDS - {"lambda_root_path"}
    return AUTOENCODER_FIELDS


def _holds_only_the_autoencoder(run_dir: Path) -> bool:
    """An autoencoder and nothing trained after it: no later stage's weights, nor its resume state."""
    later = [GENERATOR_FILE, LENGTH_FILE, DECODER_FILE]
    later += [f"{STATE_DIR}/{stage}_latest.pt" for stage in ("generator", "length", "decoder")]
    return (run_dir / AUTOENCODER_FILE).is_file() and not any((run_dir / name).is_file() for name in later)


def folder_normalizer(run_dir: Path, data_normalizer: Callable[[], Normalizer], runtime: Runtime) -> Normalizer:
    """The folder's normaliser if an earlier stage fixed one, else the data's (then saved).

    Every stage of a model must read features normalised the same way, even when a later stage
    trains on another folder; the first stage's statistics win.
    """
    if (run_dir / NORMALIZER_FILE).is_file():
        return load_normalizer(run_dir)
    normalizer = data_normalizer()
    if runtime.is_main:
        save_normalizer(run_dir, normalizer)
    barrier(runtime)
    return normalizer


def check_fine_tune_source(source: Path, run_dir: Path, needed: Sequence[str], kept: Sequence[str]) -> None:
    """Refuse an ``--init-from`` source missing one of ``needed``, or a ``run_dir`` already holding
    one of ``kept`` (files :func:`copy_from_source` would take over) that differs from the source's."""
    missing = [name for name in needed if not (source / name).is_file()]
    if missing:
        raise CheckpointError(f"--init-from {source}: {', '.join(missing)} missing (a trained model folder is "
                              "needed)")
    for name in kept:
        target = run_dir / name
        if target.is_file() and not filecmp.cmp(source / name, target, shallow=False):
            raise CheckpointError(f"{target} differs from {source / name}: fine-tune into an empty folder or one "
                                  "made by an earlier --init-from of the same model")


def copy_from_source(source: Path, run_dir: Path, names: Sequence[str], runtime: Runtime) -> None:
    """Copy the files ``names`` of a model being fine-tuned into ``run_dir`` (those already there are kept)."""
    if runtime.is_main:
        for name in names:
            if not (run_dir / name).is_file():
                with atomic_path(run_dir / name) as partial:  # a killed copy leaves no half file
                    shutil.copyfile(source / name, partial)
    barrier(runtime)


def reset_stage_files(run_dir: Path, stage: str, runtime: Runtime) -> None:
    """Remove a stage's resume state and logs, to start it over."""
    if runtime.is_main:
        (run_dir / STATE_DIR / f"{stage}_latest.pt").unlink(missing_ok=True)
        for name in (f"{stage}_train.csv", f"{stage}_val.csv"):
            (run_dir / LOG_DIR / name).unlink(missing_ok=True)
    barrier(runtime)


def prepare_text_features(config: ModelConfig, run_dir: Path, runtime: Runtime, sentence_texts: Sequence[str],
                          token_texts: Sequence[str], text_features: FrozenTextFeatureCache | None = None,
                          ) -> FrozenTextFeatureCache:
    """Frozen text features of every text a stage will read, encoded once before its first step.

    They are kept in ``cache/text_features.safetensors`` of the model folder, so a resumed
    run or a later stage encodes nothing it has seen. ``text_features`` replaces the encoders
    the config names (tests pass fakes). Rank 0 encodes and saves; the other ranks read the file.
    """
    cache_path = run_dir / CACHE_DIR / TEXT_CACHE_FILE

    def build() -> FrozenTextFeatureCache:
        return build_text_feature_cache(config, device=runtime.device, cache_path=cache_path)

    cache = text_features
    if runtime.is_main or cache is not None:
        cache = build() if cache is None else cache
        log.info("text features for %d sentence and %d token texts (cache %s)", len(set(sentence_texts)),
                 len(set(token_texts)), cache_path)
        cache.precompute(sentence_texts=sentence_texts, token_texts=token_texts)
        if runtime.is_main:
            cache.save()
    barrier(runtime)
    if cache is None:
        cache = build()  # reads what rank 0 saved
        cache.precompute(sentence_texts=sentence_texts, token_texts=token_texts)
    return cache


@dataclasses.dataclass(frozen=True)
class StageResult:
    """What a stage did: counters, wall time, why it stopped, last metrics and the weights it wrote.

    ``stop_reason`` is ``"epochs"``, ``"max_steps"`` or (generator) ``"curriculum"``; ``model`` is
    the trained network itself (unwrapped, on its training device).
    """

    stage: str
    steps: int
    epochs: int
    wall_time_s: float
    stop_reason: str
    metrics: dict[str, float]
    weights: Path
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)
    model: nn.Module | None = dataclasses.field(default=None, repr=False, compare=False)


def stage_record_path(run_dir: Path, stage: str) -> Path:
    """``train_<stage>.json``: where a stage records how it was trained."""
    return run_dir / f"train_{stage}.json"


def write_stage_record(run_dir: Path, config: StageTrainConfig, data: Mapping[str, Any], runtime: Runtime,
                       result: StageResult | None, command: Sequence[str] | None) -> None:
    """``train_<stage>.json``: the training config, data, device, command and (when done) the result."""
    if not runtime.is_main:
        return
    record: dict[str, Any] = {
        "seqmotion_version": __version__,
        "train_config": config.to_dict(),
        "data": dict(data),
        "device": str(runtime.device),
        "world_size": runtime.world_size,
        "torch_threads": torch.get_num_threads(),
        "command": None if command is None else shlex.join(command),
    }
    if result is not None:
        record.update({
            "steps": result.steps, "epochs": result.epochs, "wall_time_s": round(result.wall_time_s, 2),
            "stop_reason": result.stop_reason, "final_metrics": result.metrics, **result.extra,
        })
    save_json(stage_record_path(run_dir, config.stage), record)
