"""The folder a trained model lives in: what files it holds and how to find it.

Training writes, and :class:`~seqmotion.pipeline.SequentialMotionPipeline` reads, one folder::

    MODEL_DIR/
      model_config.json          ModelConfig (versioned)
      normalizer.safetensors     mean / std the features were normalised with (263,)
      autoencoder.safetensors    stage 1: motion autoencoder
      generator.safetensors      stage 2: the full generator (autoencoder included, fine-tuned decoder)
      decoder.safetensors        optional stage after 2: a refined motion decoder that replaces the
                                 generator's; it names (by SHA-256) the generator file it was refined from
      length.safetensors         stage 3: text-to-length estimator (optional)
      train_<stage>.json         how each stage was trained (config, data, wall time, command)

The shipped default model is such a folder inside the package (``assets/default``), so
``"default"`` works offline on a fresh install.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from seqmotion.errors import CheckpointError, InputError
from seqmotion.modelio.checkpoint import file_sha256, load_json, load_metadata, load_weights, save_weights
from seqmotion.representation import Normalizer

MODEL_CONFIG_FILE = "model_config.json"
NORMALIZER_FILE = "normalizer.safetensors"
AUTOENCODER_FILE = "autoencoder.safetensors"
GENERATOR_FILE = "generator.safetensors"
LENGTH_FILE = "length.safetensors"
DECODER_FILE = "decoder.safetensors"
DECODER_RECORD_FILE = "train_decoder.json"  # the stage's record; it names a stop_reason once the stage ends
# Metadata key of DECODER_FILE: the SHA-256 of the GENERATOR_FILE whose decoder it refines.
REFINED_FROM_KEY = "generator_sha256"
DEFAULT_NAME = "default"
DEFAULT_EVALUATOR_NAME = "evaluator"
# The shipped folders are package data of seqmotion itself (src/seqmotion/assets).
_ASSETS_DIR = Path(__file__).resolve().parent.parent / "assets"


def default_model_dir() -> Path:
    return _ASSETS_DIR / DEFAULT_NAME


def default_evaluator_dir() -> Path:
    """The evaluator trained on the default corpus, shipped so evaluation works out of the box."""
    return _ASSETS_DIR / DEFAULT_EVALUATOR_NAME


def resolve_model_dir(name_or_path: str | os.PathLike[str]) -> Path:
    """``"default"`` -> the shipped model; anything else is a folder that must hold a model config."""
    path = default_model_dir() if str(name_or_path) == DEFAULT_NAME else Path(name_or_path)
    if not path.is_dir():
        hint = " (the shipped default is missing from this install)" if str(name_or_path) == DEFAULT_NAME else ""
        raise CheckpointError(f"model folder not found: {path}{hint}")
    if not (path / MODEL_CONFIG_FILE).is_file():
        raise CheckpointError(f"{path} is not a seqmotion model folder: {MODEL_CONFIG_FILE} is missing")
    return path


def save_normalizer(folder: str | os.PathLike[str], normalizer: Normalizer, file_name: str = NORMALIZER_FILE) -> None:
    """Write ``normalizer`` as ``folder/file_name`` (float64 ``mean`` and ``std``, safetensors)."""
    save_weights(Path(folder) / file_name, {
        "mean": torch.tensor(normalizer.mean.copy(), dtype=torch.float64),
        "std": torch.tensor(normalizer.std.copy(), dtype=torch.float64),
    })


def load_normalizer(folder: str | os.PathLike[str], file_name: str = NORMALIZER_FILE) -> Normalizer:
    """The normaliser :func:`save_normalizer` wrote; a bad file raises CheckpointError."""
    path = Path(folder) / file_name
    tensors = load_weights(path)
    if set(tensors) != {"mean", "std"}:
        raise CheckpointError(f"{path} must hold exactly 'mean' and 'std'")
    try:
        return Normalizer(tensors["mean"].numpy(), tensors["std"].numpy())
    except InputError as exc:  # wrong shape, zero std, NaN
        raise CheckpointError(f"bad normaliser in {path}: {exc}") from exc


def refined_decoder_file(folder: str | os.PathLike[str]) -> Path | None:
    """The folder's refined decoder weights file, checked to belong to its generator; None if it has none.

    The decoder must have been refined from the folder's current generator: a generator
    retrained since then has a decoder of its own, and the old refinement would not match it.
    """
    folder = Path(folder)
    path = folder / DECODER_FILE
    if not path.is_file():
        return None
    refined_from = load_metadata(path).get(REFINED_FROM_KEY)
    if refined_from is None:
        raise CheckpointError(f"{path} does not say which generator it was refined from ({REFINED_FROM_KEY})")
    generator = folder / GENERATOR_FILE
    if not generator.is_file():
        raise CheckpointError(f"{path} refines a generator, but {generator} is missing")
    if refined_from != file_sha256(generator):
        raise CheckpointError(
            f"{path} was refined from another {GENERATOR_FILE} than the one in {folder} (the generator was "
            f"retrained since); run `seqmotion train decoder --no-resume --out {folder} ...` again, "
            f"or delete {DECODER_FILE}"
        )
    # The stage writes its weights at every checkpoint; a killed run's are not the refinement.
    record = folder / DECODER_RECORD_FILE
    finished = record.is_file() and "stop_reason" in load_json(record)
    if not finished:
        raise CheckpointError(
            f"the decoder refinement in {folder} has not finished ({DECODER_RECORD_FILE} names no stop_reason); "
            f"resume it with `seqmotion train decoder --out {folder} ...`, or delete {DECODER_FILE}"
        )
    return path
