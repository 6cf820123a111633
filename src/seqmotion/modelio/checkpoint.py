"""Checkpoints: safetensors weights + JSON config beside them, resumable training state.

A run folder holds::

    RUN/
      config.json             the model/training config dataclasses (with a version)
      model.safetensors       latest weights (what inference loads)
      best.safetensors        weights with the best validation loss
      state/latest.pt         optimiser, scheduler, RNG and counters (resume only)
      log.csv                 one row per logged step / epoch

Weights are safetensors; the resume state is a plain dict of tensors and numbers loaded
with ``torch.load(weights_only=True)``. Everything is written through temporary files and
renamed, so a killed job leaves the previous complete checkpoint in place.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file, save_file

from seqmotion.errors import CheckpointError
from seqmotion.fileio import atomic_path, atomic_write, read_json


def save_weights(path: str | os.PathLike[str], state_dict: Mapping[str, torch.Tensor],
                 metadata: Mapping[str, str] | None = None) -> None:
    """Save a state dict as safetensors, atomically. Tensors are made contiguous CPU copies."""
    tensors = {k: v.detach().to("cpu").contiguous() for k, v in state_dict.items()}
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp), metadata=dict(metadata or {}))


def load_weights(path: str | os.PathLike[str]) -> dict[str, torch.Tensor]:
    p = Path(path)
    if not p.exists():
        raise CheckpointError(f"weights file not found: {p}")
    try:
        return load_file(str(p))
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"cannot read {p} as safetensors: {exc}") from exc


def load_metadata(path: str | os.PathLike[str]) -> dict[str, str]:
    """The string metadata a safetensors file was saved with (empty if none)."""
    p = Path(path)
    if not p.exists():
        raise CheckpointError(f"weights file not found: {p}")
    try:
        with safe_open(str(p), framework="pt") as handle:
            return dict(handle.metadata() or {})
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"cannot read {p} as safetensors: {exc}") from exc


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes (read in 1 MiB blocks)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def save_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> None:
    with atomic_write(path) as handle:
        json.dump(data, handle, indent=2, sort_keys=True)
        handle.write("\n")


def load_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    data = read_json(path, CheckpointError, "config file")
    if not isinstance(data, dict):
        raise CheckpointError(f"{path} must hold a JSON object")
    return data


def save_training_state(path: str | os.PathLike[str], state: Mapping[str, Any]) -> None:
    """Save optimiser/RNG/counters for resuming (``torch.save`` of plain containers)."""
    with atomic_path(path) as tmp:
        torch.save(dict(state), tmp)


def load_training_state(path: str | os.PathLike[str]) -> dict[str, Any]:
    p = Path(path)
    if not p.exists():
        raise CheckpointError(f"training state not found: {p}")
    try:
        # weights_only: a resume file can only hold tensors and plain containers, never code.
        return torch.load(p, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        raise CheckpointError(f"refusing to load {p}: not a plain training state ({exc})") from exc
    except (OSError, RuntimeError, EOFError) as exc:
        raise CheckpointError(f"cannot resume from {p}: {exc}") from exc


def read_torch_checkpoint(path: str | os.PathLike[str], what: str) -> Mapping[str, Any]:
    """A ``.tar`` / ``.pt`` checkpoint of other code (official T2M / ST2M files), as a dict.

    Read with ``torch.load(weights_only=True)``, so the file can only give tensors and plain
    containers, never run code; ``what`` names the file in errors ("evaluator checkpoint", ...).
    """
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(f"{what} not found: {p}")
    try:
        checkpoint = torch.load(p, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        raise CheckpointError(f"refusing to load {p}: torch.load(weights_only=True) rejected it "
                              f"({_weights_only_reason(exc)}); only tensors and plain containers are read") from exc
    except (RuntimeError, EOFError, OSError, ValueError, IndexError, KeyError, TypeError) as exc:
        # A corrupt or foreign file surfaces as any of these from torch's reader and unpickler.
        raise CheckpointError(f"cannot read {p} as a PyTorch checkpoint: {type(exc).__name__}: {exc}") from exc
    if not isinstance(checkpoint, Mapping):
        raise CheckpointError(f"{p} must hold a dict of state dicts, got {type(checkpoint).__name__}")
    return checkpoint


def _weights_only_reason(exc: Exception) -> str:
    # torch's message is a multi-line essay; the line after "WeightsUnpickler error:" says what was refused.
    text = str(exc)
    _, marker, rest = text.partition("WeightsUnpickler error:")
    lines = [line.strip() for line in (rest if marker else text).splitlines() if line.strip()]
    reason = lines[0] if lines else type(exc).__name__
    return reason.split(". Please use")[0]
