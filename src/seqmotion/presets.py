"""The named presets, in one table: what ``paper``, ``small`` and ``tiny`` fix in every part.

Per preset: the model's sizes (:meth:`seqmotion.model.ModelConfig.preset`), each training stage's
settings (:func:`seqmotion.training.train_preset`), the evaluator's sizes
(:meth:`seqmotion.evaluation.evaluator.EvaluatorConfig.preset`) and the budget of the paper-tables
experiment (:data:`seqmotion.experiments.paper_tables.BUDGETS`). Plain data: keyword arguments of
those configs, so this module sits below all of them and imports none.

* ``paper``: the paper's / official code's sizes and recipes.
* ``small``: the shipped default, trainable on two CPU cores on the built-in corpus.
* ``tiny``: for tests; builds and steps in milliseconds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any


@dataclasses.dataclass(frozen=True)
class Preset:
    """Everything one preset fixes, as keyword arguments of the config it goes to."""

    name: str
    model: Mapping[str, int]  # ModelConfig sizes; every switch keeps its default
    training: Mapping[str, Mapping[str, Any]]  # stage -> that stage's train config fields
    evaluator: Mapping[str, int]  # EvaluatorConfig sizes ({} = the official ones)
    budget_name: str  # the experiment budget's own name (``--budget``)
    budget: Mapping[str, Any]  # Budget fields; "protocol" holds ProtocolConfig fields


# The model fields a preset sets; the rest (switches, loss weights, the curriculum) are the same
# in every preset, so a preset never decides which variant of the model is trained.
MODEL_SIZE_FIELDS = ("ae_hidden_dim", "code_dim", "text_hidden_dim", "att_dim", "hidden_dim", "latent_dim",
                     "trans_layers", "trans_heads", "trans_ff_dim", "length_hidden_dim")

_PAPER = Preset(
    name="paper",
    model={"ae_hidden_dim": 512, "code_dim": 512, "text_hidden_dim": 512, "att_dim": 512, "hidden_dim": 1024,
           "latent_dim": 128, "trans_layers": 4, "trans_heads": 4, "trans_ff_dim": 1024, "length_hidden_dim": 512},
    # The official recipes.
    training={
        "autoencoder": {"lr": 1e-4, "batch_size": 128, "epochs": 270, "window": 24, "checkpoint_every": 2000},
        "generator": {"lr": 2e-4, "batch_size": 32, "epochs": None, "grad_clip": 0.5, "checkpoint_every": 1000},
        # Not in the paper (the official code stops after the generator): twice "small"'s budget.
        "decoder": {"lr": 1e-4, "batch_size": 128, "epochs": None, "max_steps": 3000, "window": 48,
                    "generated_weight": 1.0, "pair_batch_size": 32, "val_max_batches": 20, "log_every": 100,
                    "checkpoint_every": 500},
        "length": {"lr": 1e-4, "batch_size": 64, "epochs": 300, "grad_clip": 0.5, "checkpoint_every": 2000},
        "evaluator": {"lr": 1e-4, "batch_size": 32, "epochs": 300, "checkpoint_every": 2000},
    },
    # T2M's / ST2M's sizes: the only ones that load the official evaluator checkpoints.
    evaluator={},
    # The paper's recipes in full, with 20 replications and the official MultiModality sampling.
    budget_name="full",
    budget={"autoencoder_steps": None, "generator_steps": None, "generator_stages": 0, "evaluator_epochs": None,
            "protocol": {}},
)

_SMALL = Preset(
    name="small",
    model={"ae_hidden_dim": 256, "code_dim": 128, "text_hidden_dim": 128, "att_dim": 128, "hidden_dim": 256,
           "latent_dim": 32, "trans_layers": 2, "trans_heads": 4, "trans_ff_dim": 256, "length_hidden_dim": 128},
    # Sized so that all four stages train on 2 CPU cores and the built-in corpus in a couple of
    # hours; docs/training.md has the timings and why each budget is what it is (fewer
    # autoencoder steps leave the feet jittering, a longer last curriculum stage was no better,
    # the decoder stage's generated-code term is what wins back its FID).
    # lr is raised over the paper's where the budget is steps, not epochs.
    training={
        "autoencoder": {"lr": 3e-4, "batch_size": 128, "epochs": None, "max_steps": 15000, "window": 24,
                        "val_max_batches": 20, "log_every": 100, "checkpoint_every": 1000},
        "generator": {"lr": 2e-4, "batch_size": 32, "epochs": None, "grad_clip": 0.5, "curriculum_step": 4,
                      "max_sub_epochs": 4, "sub_epoch_steps": 130, "val_max_batches": 6, "log_every": 50,
                      "checkpoint_every": 200},
        "decoder": {"lr": 1e-4, "batch_size": 64, "epochs": None, "max_steps": 1500, "window": 48,
                    "generated_weight": 1.0, "pair_batch_size": 32, "val_max_batches": 10, "log_every": 100,
                    "checkpoint_every": 250},
        "length": {"lr": 1e-3, "batch_size": 64, "epochs": 20, "grad_clip": 0.5, "val_max_batches": 20,
                   "log_every": 100, "checkpoint_every": 1000},
        "evaluator": {"lr": 3e-4, "batch_size": 32, "epochs": 8, "val_max_batches": 20, "log_every": 50,
                      "checkpoint_every": 500},
    },
    # Sized to train on two CPU cores.
    evaluator={"text_hidden": 256, "movement_hidden": 256, "movement_latent": 256, "motion_hidden": 256,
               "embedding_dim": 256},
    # The same fixed generator budget for every variant: good for comparing them, not for
    # absolute numbers (see seqmotion.experiments.paper_tables).
    budget_name="cpu",
    budget={"autoencoder_steps": 5000, "generator_steps": 400, "generator_stages": 4, "evaluator_epochs": 8,
            "protocol": {"replications": 5, "mm_texts": 50, "mm_repeats": 10, "mm_times": 10,
                         "generation_batch": 256}},
)

_TINY = Preset(
    name="tiny",
    model={"ae_hidden_dim": 16, "code_dim": 16, "text_hidden_dim": 8, "att_dim": 16, "hidden_dim": 32,
           "latent_dim": 8, "trans_layers": 1, "trans_heads": 2, "trans_ff_dim": 32, "length_hidden_dim": 16},
    training={
        "autoencoder": {"lr": 1e-3, "batch_size": 8, "epochs": 1, "max_steps": 20, "window": 8, "log_every": 5,
                        "checkpoint_every": 10, "progress": False},
        "generator": {"lr": 1e-3, "batch_size": 4, "epochs": 6, "grad_clip": 0.5, "curriculum_step": 8,
                      "max_sub_epochs": 2, "sub_epoch_steps": 3, "val_max_batches": 2, "log_every": 2,
                      "checkpoint_every": 4, "progress": False},
        "decoder": {"lr": 1e-3, "batch_size": 4, "epochs": None, "max_steps": 6, "window": 8,
                    "generated_weight": 1.0, "pair_batch_size": 2, "log_every": 2, "checkpoint_every": 3,
                    "progress": False},
        "length": {"lr": 1e-3, "batch_size": 8, "epochs": 2, "grad_clip": 0.5, "log_every": 2,
                   "checkpoint_every": 4, "progress": False},
        "evaluator": {"lr": 1e-3, "batch_size": 4, "epochs": 2, "log_every": 2, "checkpoint_every": 4,
                      "progress": False},
    },
    evaluator={"text_hidden": 16, "movement_hidden": 16, "movement_latent": 16, "motion_hidden": 16,
               "embedding_dim": 16},
    # R-precision in batches of 4: a tiny corpus has too few test pairs for the official 32.
    budget_name="tiny",
    budget={"autoencoder_steps": 10, "generator_steps": 8, "generator_stages": 2, "evaluator_epochs": 1,
            "protocol": {"replications": 2, "batch_size": 4, "diversity_times": 8, "mm_texts": 4, "mm_repeats": 3,
                         "mm_times": 2, "jerk_window": 8}},
)

PRESETS: Mapping[str, Preset] = {p.name: p for p in (_PAPER, _SMALL, _TINY)}
PRESET_NAMES: tuple[str, ...] = tuple(PRESETS)

__all__ = ["MODEL_SIZE_FIELDS", "PRESETS", "PRESET_NAMES", "Preset"]
