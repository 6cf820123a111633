"""Loading a safetensors file into a module, every mismatch named before anything is allocated."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path

import torch
from safetensors import SafetensorError, safe_open
from torch import nn

from seqmotion.errors import CheckpointError
from seqmotion.modelio.checkpoint import load_weights


def check_weights_fit(build: Callable[[], nn.Module], path: os.PathLike[str] | str) -> None:
    """Compare the shapes ``build()`` would make with those the safetensors header of ``path``
    declares, before anything is allocated: the module is built on the meta device and the file's
    tensors are not read. A config whose sizes do not match its weights (a typo, a tampered
    file asking for a 10^9-wide layer) is refused here instead of after a huge allocation."""
    with torch.device("meta"):
        expected = {key: tuple(value.shape) for key, value in build().state_dict().items()}
    if not Path(path).is_file():
        raise CheckpointError(f"weights file not found: {path}")
    try:
        with safe_open(str(path), framework="pt") as handle:
            declared = {key: tuple(handle.get_slice(key).get_shape()) for key in handle.keys()}  # noqa: SIM118
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"cannot read {path} as safetensors: {exc}") from exc
    check_same_keys(expected, declared, path)
    for key, shape in expected.items():
        if declared[key] != shape:
            raise CheckpointError(f"{path}: {key} has shape {declared[key]} but model_config.json needs {shape}")


def check_same_keys(expected: Mapping[str, object], found: Mapping[str, object], path: os.PathLike[str] | str) -> None:
    missing = sorted(set(expected) - set(found))
    unexpected = sorted(set(found) - set(expected))
    if missing or unexpected:
        parts = []
        if missing:
            parts.append(f"missing {len(missing)} tensor(s) such as {missing[0]!r}")
        if unexpected:
            parts.append(f"{len(unexpected)} unexpected tensor(s) such as {unexpected[0]!r}")
        raise CheckpointError(f"{path} does not match its model_config.json: {', '.join(parts)}")


def load_module_weights(module: nn.Module, path: os.PathLike[str] | str) -> None:
    """Load the safetensors file ``path`` into ``module``, naming what does not fit."""
    tensors = load_weights(path)
    expected = module.state_dict()
    check_same_keys(expected, tensors, path)
    for key, value in expected.items():
        if tuple(tensors[key].shape) != tuple(value.shape):
            raise CheckpointError(
                f"{path}: {key} has shape {tuple(tensors[key].shape)} but model_config.json needs {tuple(value.shape)}"
            )
    module.load_state_dict(tensors)
