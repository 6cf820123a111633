"""Convert a released ST2M or T2M generator run into an ordinary seqmotion model folder.

An official run folder is what the official training scripts leave in
``checkpoints/<dataset>/<name>/``: ``opt.txt`` (the options, ``key: value`` lines),
``model/latest.tar`` (``torch.save`` of one state dict per module plus the optimisers) and, for
T2M, ``meta/mean.npy`` / ``meta/std.npy``. The sizes come from ``opt.txt`` and are checked
against every tensor's shape; the transition transformer's sizes, which ``opt.txt`` does not
record, come from its tensor shapes (its head count cannot be read from them and is the official
constructor's 4).

Every official parameter maps to exactly one of ours (ST2M's ``mu_net`` and ``logvar_net`` are
stacked into our one ``head``). T2M has no previous-text projection: its ``z2init`` layers read
the word BiGRU's sentence feature directly, so our projection is set to the identity. The
official-behaviour switches of :class:`~seqmotion.model.config.ModelConfig` are set so the
converted model computes as the official generation code does: ST2M's time-to-arrival
``49 - t`` (T2M's is the remaining length, ours), the backward-half flip of the word features,
the first attention query from ``z2init(G)``, the softmax over padding, and the official
curriculum and validation choices for further training.

The motion autoencoder comes from the generator file (``mov_enc`` / ``mov_dec``): the official
generation code reads it from there, and the generator training fine-tunes the decoder, so the
autoencoder run's own decoder differs. ``--decomp`` only cross-checks the encoder.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

from seqmotion.errors import CheckpointError, InputError
from seqmotion.fileio import atomic_write, load_npy, read_text_file
from seqmotion.model.config import ModelConfig
from seqmotion.model.generator import SequentialMotionGenerator
from seqmotion.model.layers import sinusoidal_table
from seqmotion.modelio import pretrained
from seqmotion.modelio.checkpoint import file_sha256, read_torch_checkpoint, save_weights
from seqmotion.representation import Normalizer

log = logging.getLogger(__name__)

OfficialSource = Literal["st2m", "t2m"]
OFFICIAL_SOURCES: tuple[OfficialSource, ...] = ("st2m", "t2m")
CONVERSION_RECORD_FILE = "conversion.json"

# Module state dicts each official generator file holds.
_MODULES: dict[OfficialSource, tuple[str, ...]] = {
    "t2m": ("text_enc", "att_layer", "seq_pri", "seq_post", "seq_dec", "mov_enc", "mov_dec"),
    "st2m": ("text_enc", "att_layer", "seq_pri", "seq_post", "seq_dec", "mov_enc", "mov_dec", "tran_infer",
             "his_text_enc"),
}
# Entries beside the modules that inference does not need: training counters and optimisers.
_IGNORED_ENTRIES = re.compile(r"^(opt_\w+|ep|total_it|sub_ep|sl_len|epoch|iter)$")
# Official tensors that are not parameters of ours: sinusoid tables we recompute (and compare),
# and the frozen CLIP model that the official ST2M save writes inside ``his_text_enc``.
_RECOMPUTED = re.compile(r"^(seq_pri|seq_post|seq_dec)\.positional_encoder\.pe$|^tran_infer\.sequence_pos_encoder\.pe$")
_FROZEN_CLIP = re.compile(r"^his_text_enc\.clip_model\.")

_REQUIRED_OPTIONS = ("dim_text_hidden", "dim_att_vec", "dim_z", "dim_pri_hidden", "dim_pos_hidden", "dim_dec_hidden",
                     "dim_movement_enc_hidden", "dim_movement_dec_hidden", "dim_movement_latent", "unit_length",
                     "n_layers_pri", "n_layers_pos", "n_layers_dec")
# The official transition transformer's head count: a constructor default, not an option, and
# not readable from the tensor shapes.
_OFFICIAL_TRANSITION_HEADS = 4
# ST2M's segmented training starts at 4 snippets on BABEL-TEACH and 10 on STDM (and T2M's data).
_BABEL_START_SNIPPETS = 4
_DEFAULT_START_SNIPPETS = 10


@dataclasses.dataclass(frozen=True)
class ConversionResult:
    """What :func:`convert_checkpoint` wrote."""

    model_dir: Path
    config: ModelConfig
    source: OfficialSource
    num_values: int  # parameter values taken from the official file


def read_opt_file(path: str | Path) -> dict[str, Any]:
    """The options of an official ``opt.txt``: ``key: value`` lines between the banner lines.

    Values become bool, int or float where they read as one, else stay strings.
    """
    text = read_text_file(path, CheckpointError, "official options file")
    options: dict[str, Any] = {}
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("---"):
            continue
        key, sep, value = line.partition(":")
        if not sep or not key.strip():
            raise CheckpointError(f"{path}:{number}: expected 'key: value', got {line[:60]!r}")
        options[key.strip()] = _option_value(value.strip())
    return options


def _option_value(value: str) -> Any:
    if value in ("True", "False"):
        return value == "True"
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def official_switches(source: OfficialSource) -> dict[str, Any]:
    """The :class:`ModelConfig` fields that make a model compute and validate as the official
    ``source`` code (the curriculum's patience and stage size come from each run's ``opt.txt``)."""
    return {
        "time_to_arrival": "official" if source == "st2m" else "remaining",
        "flip_backward_words": True, "first_query": "generator_state", "attention_padding_mask": False,
        "validation_latent": "posterior",
    }


def convert_checkpoint(source: OfficialSource, run_dir: str | Path, out: str | Path,
                       decomp_dir: str | Path | None = None, checkpoint_file: str = "latest.tar",
                       normalizer_dir: str | Path | None = None) -> ConversionResult:
    """Convert the official run in ``run_dir`` into the model folder ``out`` (created if needed)."""
    if source not in OFFICIAL_SOURCES:
        raise InputError(f"--from must be one of {', '.join(OFFICIAL_SOURCES)}, got {source!r}")
    run = Path(run_dir)
    if not run.is_dir():
        raise InputError(f"official run folder not found: {run}")
    folder = Path(out)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise InputError(f"{folder} is not an empty folder: convert into a new or empty one, so no file of another "
                         "model stays beside the converted one")
    options = read_opt_file(run / "opt.txt")
    weights_path = _generator_file(run, checkpoint_file)
    checkpoint = read_torch_checkpoint(weights_path, "official generator checkpoint")
    official = _flatten_modules(checkpoint, source, weights_path)
    try:
        config = _config_from(source, options, official, weights_path)
        model = SequentialMotionGenerator(config)
        state = _map_state_dict(source, official, model, weights_path)
        model.load_state_dict(state, strict=True)
    except (KeyError, IndexError, ValueError, RuntimeError, TypeError) as exc:
        # A tensor missing from a module the checks above found, or one of an impossible shape.
        detail = f"no tensor {exc}" if isinstance(exc, KeyError) else f"{type(exc).__name__}: {exc}"
        raise CheckpointError(f"{weights_path} is not a well-formed official {source.upper()} generator ({detail})"
                              ) from exc
    decomp_path = None
    if decomp_dir is not None:
        decomp_path = _check_decomp(Path(decomp_dir), official)
    normalizer, normalizer_from = _find_normalizer(run, None if decomp_dir is None else Path(decomp_dir),
                                                   None if normalizer_dir is None else Path(normalizer_dir))

    num_values = sum(int(v.numel()) for k, v in official.items() if _is_converted(k))
    record = {
        "converted_from": source,
        "run_dir": str(run.resolve()),
        "generator_file": str(weights_path.resolve()),
        "generator_sha256": file_sha256(weights_path),
        "opt_sha256": file_sha256(run / "opt.txt"),
        "decomp_file": None if decomp_path is None else str(decomp_path.resolve()),
        "decomp_sha256": None if decomp_path is None else file_sha256(decomp_path),
        "normalizer_from": str(normalizer_from.resolve()),
        "options": options,
        "official_values": num_values,
        "note": "official-behaviour switches set; see docs/official-checkpoints.md",
    }
    _write_model_folder(folder, config, normalizer, model, record)
    log.info("converted %s run %s (%d values) -> %s", source, run, num_values, folder)
    return ConversionResult(model_dir=folder, config=config, source=source, num_values=num_values)


def _write_model_folder(folder: Path, config: ModelConfig, normalizer: Normalizer, model: SequentialMotionGenerator,
                        record: Mapping[str, Any]) -> None:
    """Write the folder's files beside it and rename them into place together, so a killed
    conversion leaves no half-written model folder (only a hidden ``.converting-*`` one)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{folder.name}.converting-", dir=folder.parent))
    try:
        config.save(staging / pretrained.MODEL_CONFIG_FILE)
        pretrained.save_normalizer(staging, normalizer)
        save_weights(staging / pretrained.GENERATOR_FILE, model.state_dict())
        save_weights(staging / pretrained.AUTOENCODER_FILE, model.autoencoder.state_dict())
        with atomic_write(staging / CONVERSION_RECORD_FILE) as handle:
            handle.write(json.dumps(record, indent=2, sort_keys=True) + "\n")
        if folder.exists():
            folder.rmdir()  # empty (checked before any work)
        os.replace(staging, folder)
    finally:
        if staging.exists():
            shutil.rmtree(staging)


# Reading ---------------------------------------------------------------------------------


def _generator_file(run: Path, name: str) -> Path:
    path = run / "model" / name
    if path.is_file():
        return path
    found = sorted(p.name for p in (run / "model").glob("*.tar")) if (run / "model").is_dir() else []
    hint = f"; found {', '.join(found)} (pick one with --checkpoint-file)" if found else ""
    raise InputError(f"official generator checkpoint not found: {path}{hint}")


def _flatten_modules(checkpoint: Mapping[str, Any], source: OfficialSource, path: Path) -> dict[str, torch.Tensor]:
    """``{"module.tensor": value}`` over the module state dicts; refuses unknown entries."""
    missing = [m for m in _MODULES[source] if m not in checkpoint]
    if missing:
        hint = " (a T2M file? use --from t2m)" if source == "st2m" and "tran_infer" in missing else ""
        raise CheckpointError(f"{path} is not an official {source.upper()} generator: missing "
                              f"{', '.join(missing)}{hint}")
    unknown = [str(k) for k in checkpoint if k not in _MODULES[source] and not _IGNORED_ENTRIES.match(str(k))]
    if unknown:
        hint = " (an ST2M file? use --from st2m)" if source == "t2m" and "tran_infer" in unknown else ""
        raise CheckpointError(f"{path}: unknown entr{'y' if len(unknown) == 1 else 'ies'} "
                              f"{', '.join(unknown[:5])}{hint}")
    flat: dict[str, torch.Tensor] = {}
    for module in _MODULES[source]:
        state = checkpoint[module]
        if not isinstance(state, Mapping):
            raise CheckpointError(f"{path}: {module} must be a state dict, got {type(state).__name__}")
        for key, value in state.items():
            if not isinstance(value, torch.Tensor):
                raise CheckpointError(f"{path}: {module}.{key} is a {type(value).__name__}, not a tensor")
            flat[f"{module}.{key}"] = value
    return flat


def _is_converted(key: str) -> bool:
    return not (_RECOMPUTED.match(key) or _FROZEN_CLIP.match(key))


def _option(options: Mapping[str, Any], name: str, default: int | None = None) -> int:
    value = options.get(name, default)
    if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
        raise CheckpointError(f"opt.txt: {name} must be a positive integer, got {value!r}")
    return value


def _float_option(options: Mapping[str, Any], name: str, default: float) -> float:
    value = options.get(name, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise CheckpointError(f"opt.txt: {name} must be a non-negative number, got {value!r}")
    return float(value)


def _config_from(source: OfficialSource, options: Mapping[str, Any], official: Mapping[str, torch.Tensor],
                 path: Path) -> ModelConfig:
    missing = [name for name in _REQUIRED_OPTIONS if name not in options]
    if missing:
        raise CheckpointError(f"opt.txt lacks {', '.join(missing)}: not an official T2M / ST2M generator run")
    size = {name: _option(options, name) for name in _REQUIRED_OPTIONS}
    for name in ("n_layers_pri", "n_layers_pos", "n_layers_dec"):
        if size[name] != 1:
            # The official stacked cells feed every layer the same input; ours stack properly.
            raise CheckpointError(f"opt.txt: {name} = {size[name]}; only single-layer official models convert exactly")
    hidden = {size["dim_pri_hidden"], size["dim_pos_hidden"], size["dim_dec_hidden"]}
    if len(hidden) != 1:
        raise CheckpointError(f"opt.txt: dim_pri_hidden, dim_pos_hidden and dim_dec_hidden differ ({sorted(hidden)}); "
                              "seqmotion's VAE has one hidden size")
    if size["dim_movement_enc_hidden"] != size["dim_movement_dec_hidden"]:
        raise CheckpointError("opt.txt: dim_movement_enc_hidden and dim_movement_dec_hidden differ; seqmotion's "
                              "autoencoder has one hidden size")
    if size["unit_length"] != 4:
        raise CheckpointError(f"opt.txt: unit_length = {size['unit_length']}; seqmotion's autoencoder needs 4")
    if 2 * size["dim_text_hidden"] != size["dim_dec_hidden"]:
        # ST2M's builders need it (z2init reads the projected CLIP feature); for T2M our sentence
        # projection stands in as the identity, which needs the same widths.
        raise CheckpointError("opt.txt: 2 * dim_text_hidden must equal dim_dec_hidden for seqmotion to convert it")
    if _option(options, "dim_pose", 263) != 263:
        raise CheckpointError(f"opt.txt: dim_pose = {options['dim_pose']}; seqmotion runs HumanML3D's 263-d "
                              "features only (a KIT-ML model has 251)")
    max_frames = _option(options, "max_motion_length", 196)
    dataset = str(options.get("dataset_name", ""))
    fields: dict[str, Any] = dict(
        feature_dim=263, contact_dim=4, unit_length=4, max_segment_frames=int(max_frames),
        ae_hidden_dim=size["dim_movement_enc_hidden"], code_dim=size["dim_movement_latent"],
        local_text_encoder="glove", text_hidden_dim=size["dim_text_hidden"], att_dim=size["dim_att_vec"],
        hidden_dim=size["dim_dec_hidden"], latent_dim=size["dim_z"], num_gru_layers=1,
        max_positions=_table_rows(official, "seq_dec.positional_encoder.pe", 300),
        lambda_kl=_float_option(options, "lambda_kld", 0.01),
        teacher_forcing_ratio=_float_option(options, "tf_ratio", 0.4),
        curriculum_max_sub_epochs=_option(options, "max_sub_epoch", 50),
        curriculum_start_snippets=_BABEL_START_SNIPPETS if "BABEL" in dataset.upper() else _DEFAULT_START_SNIPPETS,
        **official_switches(source),
        # The official trainer ends a stage after early_stop_count + 1 non-improving sub-epochs,
        # and its loaders drop the last incomplete batch, so a stage needs a full batch of pairs.
        curriculum_patience=_option(options, "early_stop_count", 3) + 1,
        curriculum_min_stage_items=_option(options, "batch_size", 32),
    )
    if source == "st2m":
        layers = {int(m.group(1)) for k in official
                  if (m := re.match(r"tran_infer\.seqTransEncoder\.layers\.(\d+)\.", k))}
        tokens = sorted(k for k in official if re.fullmatch(r"tran_infer\.trans_token_\d+", k))
        if not layers or not tokens:
            raise CheckpointError(f"{path}: tran_infer has no encoder layers or no transition tokens")
        latent = official["tran_infer.seqTransEncoder.layers.0.self_attn.in_proj_weight"].shape[1]
        if latent != size["dim_movement_latent"]:
            raise CheckpointError(f"{path}: the transition transformer is {latent}-d but the snippet codes are "
                                  f"{size['dim_movement_latent']}-d (opt.txt dim_movement_latent)")
        fields.update(mode="st2m", global_text_encoder="clip", num_trans_tokens=len(tokens),
                      trans_layers=max(layers) + 1, trans_heads=_OFFICIAL_TRANSITION_HEADS,
                      trans_ff_dim=int(official["tran_infer.seqTransEncoder.layers.0.linear1.weight"].shape[0]),
                      trans_dropout=0.1, lambda_trans=_float_option(options, "lambda_transition", 0.1))
    else:
        fields.update(mode="t2m", use_l2g=False, use_transition_module=False, lambda_trans=0.0)
    try:
        return ModelConfig(**fields)
    except InputError as exc:
        raise CheckpointError(f"the sizes in {path.parent.parent / 'opt.txt'} make no seqmotion model: {exc}") from exc


def _table_rows(official: Mapping[str, torch.Tensor], key: str, default: int) -> int:
    table = official.get(key)
    return default if table is None else int(table.shape[0])


# Key mapping -----------------------------------------------------------------------------

# (official prefix, our prefix); the rest of each key is the same on both sides.
_PREFIXES: tuple[tuple[str, str], ...] = (
    ("text_enc.hidden", "local_text.initial_hidden"),
    ("text_enc.pos_emb.", "local_text.pos_embed."),
    ("text_enc.input_emb.", "local_text.input_proj."),
    ("text_enc.gru.", "local_text.gru."),
    ("att_layer.W_q.", "fusion.query_proj."),
    ("att_layer.W_k.", "fusion.key_proj."),
    ("att_layer.W_v.", "fusion.value_proj."),
    ("mov_enc.main.0.", "autoencoder.encoder.conv1."),
    ("mov_enc.main.3.", "autoencoder.encoder.conv2."),
    ("mov_enc.out_net.", "autoencoder.encoder.out."),
    ("mov_dec.main.0.", "autoencoder.decoder.deconv1."),
    ("mov_dec.main.2.", "autoencoder.decoder.deconv2."),
    ("mov_dec.out_net.", "autoencoder.decoder.out."),
    ("tran_infer.seqTransEncoder.", "transition.encoder."),
    ("his_text_enc.input_emb.", "previous_text_projection.proj."),
)
_CELLS = {"seq_pri": "vae.prior", "seq_post": "vae.posterior", "seq_dec": "vae.generator"}
_CELL_PARTS = (("emb.", "embed."), ("gru.0.", "cells.0."), ("z2init.", "init_proj."), ("output.", "output."))


def _our_key(key: str) -> str | None:
    for theirs, ours in _PREFIXES:
        if key.startswith(theirs):
            return ours + key[len(theirs):]
    module, _, rest = key.partition(".")
    if module in _CELLS:
        for theirs, ours in _CELL_PARTS:
            if rest.startswith(theirs):
                return f"{_CELLS[module]}.{ours}{rest[len(theirs):]}"
    return None


def _map_state_dict(source: OfficialSource, official: Mapping[str, torch.Tensor], model: SequentialMotionGenerator,
                    path: Path) -> dict[str, torch.Tensor]:
    expected = model.state_dict()
    state: dict[str, torch.Tensor] = {}
    unknown = []
    for key, value in official.items():
        if _FROZEN_CLIP.match(key):
            continue
        if _RECOMPUTED.match(key):
            _check_table(key, value, path)
            continue
        if re.fullmatch(r"(seq_pri|seq_post)\.(mu_net|logvar_net)\.(weight|bias)", key):
            continue  # stacked into our head below
        if re.fullmatch(r"tran_infer\.trans_token_\d+", key):
            continue  # stacked into our tokens below
        ours = _our_key(key)
        if ours is None or ours not in expected:
            unknown.append(key)
            continue
        state[ours] = value
    if unknown:
        raise CheckpointError(f"{path}: no seqmotion parameter for {', '.join(unknown[:5])}"
                              + (" ..." if len(unknown) > 5 else ""))
    for module, ours in (("seq_pri", "vae.prior"), ("seq_post", "vae.posterior")):
        for part in ("weight", "bias"):
            # Our head is one Linear whose first half is the mean and second the log-variance.
            state[f"{ours}.head.{part}"] = torch.cat([official[f"{module}.mu_net.{part}"],
                                                      official[f"{module}.logvar_net.{part}"]], dim=0)
    if source == "st2m":
        count = model.config.num_trans_tokens
        state["transition.tokens"] = torch.stack([official[f"tran_infer.trans_token_{i}"] for i in range(count)])
    else:
        # T2M's z2init reads the sentence feature itself: our projection in front is the identity.
        width = model.config.hidden_dim
        state["current_text_projection.proj.weight"] = torch.eye(width)
        state["current_text_projection.proj.bias"] = torch.zeros(width)
    missing = [k for k in expected if k not in state]
    if missing:
        raise CheckpointError(f"{path}: the official file gives no value for {', '.join(missing[:5])}")
    for key, value in state.items():
        if tuple(value.shape) != tuple(expected[key].shape):
            raise CheckpointError(f"{path}: {key} has shape {tuple(value.shape)} but the sizes in opt.txt give "
                                  f"{tuple(expected[key].shape)}")
        state[key] = value.to(expected[key].dtype)
    return state


def _check_table(key: str, value: torch.Tensor, path: Path) -> None:
    # The official sinusoid tables are deterministic; ours are recomputed with the same formula.
    table = value.reshape(value.shape[0], -1)
    ours = sinusoidal_table(table.shape[0], table.shape[1])
    if not torch.allclose(table.float(), ours, atol=1e-4):
        raise CheckpointError(f"{path}: {key} is not the standard sinusoid table seqmotion recomputes")


def _check_decomp(decomp: Path, official: Mapping[str, torch.Tensor]) -> Path:
    """The autoencoder run must hold the encoder the generator was trained on; returns its file."""
    path = decomp / "model" / "latest.tar"
    checkpoint = read_torch_checkpoint(path, "official autoencoder checkpoint (--decomp)")
    encoder = checkpoint.get("movement_enc")
    if not isinstance(encoder, Mapping):
        raise CheckpointError(f"{decomp}: not an official motion autoencoder run (no movement_enc)")
    for key, value in encoder.items():
        ours = official.get(f"mov_enc.{key}")
        if ours is None or not isinstance(value, torch.Tensor) or ours.shape != value.shape:
            raise CheckpointError(f"{decomp}: movement_enc.{key} does not fit the generator's mov_enc")
        if not torch.equal(ours, value):
            log.warning("%s: movement_enc.%s differs from the generator file's mov_enc; the generator's is used",
                        decomp, key)
    return path


def _find_normalizer(run: Path, decomp: Path | None, given: Path | None) -> tuple[Normalizer, Path]:
    """Mean / Std: ``--normalizer DIR``, else the run's ``meta/``, else the autoencoder run's."""
    candidates = [given] if given is not None else [run / "meta"] + ([decomp / "meta"] if decomp else [])
    for folder in candidates:
        for mean_name, std_name in (("mean.npy", "std.npy"), ("Mean.npy", "Std.npy")):
            if (folder / mean_name).is_file() and (folder / std_name).is_file():
                try:
                    return Normalizer(np.asarray(load_npy(folder / mean_name), dtype=np.float64),
                                      np.asarray(load_npy(folder / std_name), dtype=np.float64)), folder
                except InputError as exc:
                    raise CheckpointError(f"{folder}: unusable mean / std: {exc}") from exc
    where = ", ".join(str(c) for c in candidates)
    raise InputError(f"no mean.npy / std.npy in {where}: give the dataset's Mean.npy / Std.npy folder with "
                     "--normalizer DIR")
