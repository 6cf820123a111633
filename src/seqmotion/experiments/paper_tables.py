"""The paper's Tables 2, 4 and 5 on a sequential dataset: train what is missing, evaluate, write Markdown.

    seqmotion experiments paper-tables --data CORPUS --budget cpu --work WORK --out docs/results.md

Everything is kept under ``WORK`` and reused by a rerun (so a killed run continues where it
stopped): ``evaluator/``, ``autoencoder/`` (the motion autoencoder every variant shares, as in
the paper, where all variants differ only in the generator), ``runs/<variant>/`` (one model
folder per generator variant) and ``results/<row>.json`` (one evaluated table row).

Budgets:

* ``cpu``: the ``small`` model and evaluator sizes, the autoencoder 5,000 steps, every generator
  one sub-epoch of at most 100 steps per stage of a 4-stage curriculum (10, 23, 36, 49 snippets:
  301 steps on the built-in corpus, whose first stage holds one batch) and a variant without the
  curriculum as many steps at full length, the evaluator 8 epochs, and 5 replications with
  MultiModality over 50 texts × 10 generations. About two hours on 2 CPU cores. Its generators
  are far from converged: a fixed, equal budget for every variant, good for comparing them, not
  for absolute numbers.
* ``tiny``: seconds, for tests only.
* ``full``: the paper's sizes and recipes: the autoencoder 270 epochs, every
  generator the official curriculum to 196 frames, the evaluator 300 epochs, 20 replications
  with the official MultiModality sampling (100 texts × 30). Meant for a GPU (days on CPU).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import re
import shutil
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from seqmotion.errors import InputError
from seqmotion.evaluation.metrics import Estimate
from seqmotion.evaluation.protocol import (
    METRICS,
    PAPER_OPTIONS,
    ProtocolConfig,
    estimates_to_json,
    format_table,
)
from seqmotion.fileio import write_text
from seqmotion.model.config import ModelConfig
from seqmotion.modelio import pretrained
from seqmotion.modelio.checkpoint import file_sha256, load_json, save_json
from seqmotion.pipeline import GenerationOptions
from seqmotion.presets import PRESETS, Preset
from seqmotion.training.config import (
    AutoencoderTrainConfig,
    EvaluatorTrainConfig,
    GeneratorTrainConfig,
    curriculum_stages,
    train_preset,
)

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Budget:
    """How much every part of the experiment trains and how thoroughly it is evaluated."""

    name: str
    model_preset: str
    evaluator_preset: str
    autoencoder_steps: int | None  # None: the preset's epochs
    generator_steps: int | None  # None: the preset's full curriculum; else the same total for every variant
    generator_stages: int  # curriculum stages when generator_steps is set
    evaluator_epochs: int | None
    protocol: ProtocolConfig


def _budget(preset: Preset) -> Budget:
    """The experiment budget that ``preset`` names (its model and evaluator sizes are the preset's)."""
    fields = dict(preset.budget)
    protocol = ProtocolConfig(**fields.pop("protocol"))
    return Budget(name=preset.budget_name, model_preset=preset.name, evaluator_preset=preset.name,
                  protocol=protocol, **fields)


# One budget per preset (seqmotion.presets), by the budget's own name, alphabetically.
BUDGETS: dict[str, Budget] = {b.name: b for b in sorted(map(_budget, PRESETS.values()), key=lambda b: b.name)}


@dataclasses.dataclass(frozen=True)
class Variant:
    """A generator to train: a baseline mode or an ablation of the paper's model."""

    key: str
    mode: str = "st2m"
    changes: tuple[tuple[str, Any], ...] = ()

    def model_config(self, preset: str) -> ModelConfig:
        return dataclasses.replace(ModelConfig.preset(preset, self.mode), **dict(self.changes))


VARIANTS: dict[str, Variant] = {v.key: v for v in (
    Variant("ours"),
    Variant("t2m", mode="t2m"),
    Variant("t2m_joint", mode="t2m_joint"),
    Variant("compulsion_code", mode="compulsion_code"),
    Variant("no_transition", changes=(("use_transition_module", False),)),
    Variant("no_l2g", changes=(("use_l2g", False),)),
    Variant("no_transition_loss", changes=(("lambda_trans", 0.0),)),
    Variant("no_segmented", changes=(("curriculum", False),)),
    Variant("k1", changes=(("num_trans_tokens", 1),)),
    Variant("k3", changes=(("num_trans_tokens", 3),)),
    Variant("k5", changes=(("num_trans_tokens", 5),)),
)}


@dataclasses.dataclass(frozen=True)
class Row:
    """One table row: a variant generated with some inference options (or the real motions)."""

    key: str
    title: str
    variant: str | None  # None: the real motions, or ``model_dir``
    # How the pairs are generated: the paper's protocol (every segment decoded on its own, for
    # every method alike) unless the row measures an inference option.
    options: GenerationOptions = PAPER_OPTIONS
    model_dir: str | None = None  # an extra, already trained model (``--also``)


ROWS: dict[str, Row] = {r.key: r for r in (
    Row("real", "Real motions", None),
    Row("t2m", "T2M", "t2m"),
    Row("t2m_joint", "T2M-Joint", "t2m_joint"),
    Row("compulsion_code", "Compulsion-Code", "compulsion_code"),
    Row("ours", "Ours", "ours"),
    Row("ours_slerp", "Ours (Slerp)", "ours", options=PAPER_OPTIONS.replace(slerp=True)),
    Row("ours_joint", "Ours (joint decoding, seqmotion's default)", "ours",
        options=PAPER_OPTIONS.replace(decoding="joint")),
    Row("no_transition", "w/o Transition reasoning module", "no_transition"),
    Row("no_l2g", "w/o L2G semantic fusion module", "no_l2g"),
    Row("no_transition_loss", "w/o Transition loss", "no_transition_loss"),
    Row("no_segmented", "w/o Segmented training strategy", "no_segmented"),
    Row("k1", "1 snippet code", "k1"),
    Row("k2", "2 snippet codes", "ours"),
    Row("k3", "3 snippet codes", "k3"),
    Row("k5", "5 snippet codes", "k5"),
)}

TABLES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("Table 2", "Methods", ("real", "t2m", "t2m_joint", "compulsion_code", "ours", "ours_slerp", "ours_joint")),
    ("Table 4", "Ablations", ("real", "no_transition", "no_l2g", "no_transition_loss", "no_segmented", "ours")),
    ("Table 5", "Number of inferred snippet codes K", ("real", "k1", "k2", "k3", "k5")),
)

# The paper's own numbers on BABEL-TEACH (Tables 2, 4, 5): top-1, top-2, top-3, FID, MM-Dist, TF.
# They are on another dataset and another evaluator: quoted for the direction of each effect only.
PAPER_NUMBERS: dict[str, tuple[float | None, ...]] = {
    "Table 2/real": (0.560, 0.750, 0.834, 0.001, 3.448, None),
    "Table 2/t2m": (0.376, 0.543, 0.647, 6.890, 5.218, 1.108),
    "Table 2/t2m_joint": (0.373, 0.534, 0.640, 2.727, 4.983, None),
    "Table 2/compulsion_code": (0.432, 0.613, 0.717, 3.726, 4.612, 0.348),
    "Table 2/ours": (0.542, 0.728, 0.818, 1.628, 3.662, 0.177),
    "Table 2/ours_slerp": (0.519, 0.705, 0.803, 1.548, 3.797, 0.036),
    "Table 4/real": (0.561, 0.747, 0.836, 0.002, 3.449, None),
    "Table 4/no_transition": (0.535, 0.713, 0.805, 2.190, 3.719, 0.594),
    "Table 4/no_l2g": (0.440, 0.621, 0.720, 4.592, 4.593, 0.151),
    "Table 4/no_transition_loss": (0.525, 0.706, 0.801, 1.766, 3.797, 0.293),
    "Table 4/no_segmented": (0.500, 0.684, 0.783, 2.164, 4.041, 0.328),
    "Table 4/ours": (0.542, 0.726, 0.817, 1.588, 3.655, 0.177),
    "Table 5/real": (0.561, 0.750, 0.834, 0.002, 3.449, None),
    "Table 5/k1": (0.517, 0.693, 0.786, 2.027, 3.845, 0.173),
    "Table 5/k2": (0.540, 0.725, 0.816, 1.602, 3.662, 0.177),
    "Table 5/k3": (0.522, 0.702, 0.796, 2.050, 3.838, 0.175),
    "Table 5/k5": (0.504, 0.687, 0.785, 1.781, 3.913, 0.213),
}
PAPER_COLUMNS = ("top-1", "top-2", "top-3", "FID", "MM-Dist", "Transition")


def budget_named(name: str) -> Budget:
    if name not in BUDGETS:
        raise InputError(f"unknown budget {name!r}; choose one of {', '.join(BUDGETS)}")
    return BUDGETS[name]


# Training --------------------------------------------------------------------------------


def _stage_done(folder: Path, stage: str) -> bool:
    record = folder / f"train_{stage}.json"
    return record.is_file() and "stop_reason" in load_json(record)


def curriculum_steps(stages: Sequence[int], pair_snippets: Sequence[int], batch_size: int, cap: int) -> int:
    """Optimiser steps of one sub-epoch per stage: a stage trains on the pairs within its limit.

    Mirrors :meth:`TrainingLoop.epoch_batches` (the last partial batch is dropped unless it is the
    only one) capped at ``cap`` batches. The first stages of the corpus hold few pairs (20 pairs
    have both segments within 10 snippets), so this is less than ``stages × cap``.
    """
    counts = np.searchsorted(np.sort(np.asarray(pair_snippets)), stages, side="right")
    return int(sum(min(cap, max(1, n // batch_size)) for n in counts if n > 0))


def generator_train_config(budget: Budget, model_config: ModelConfig,
                           pair_snippets: Sequence[int] | None = None) -> GeneratorTrainConfig:
    """The budget's generator settings: the same number of optimiser steps for every variant.

    With the curriculum a variant runs one capped sub-epoch per stage; ``pair_snippets`` (the
    curriculum length max(A, B) of every training pair) tells how many steps that is, and a
    variant without the curriculum gets exactly as many at full length.
    """
    preset = train_preset("generator", budget.model_preset)
    assert isinstance(preset, GeneratorTrainConfig)
    if budget.generator_steps is None:
        return preset
    sub_epoch_steps = budget.generator_steps // budget.generator_stages
    span = model_config.max_snippets - model_config.curriculum_start_snippets
    step = max(1, math.ceil(span / (budget.generator_stages - 1)))
    with_curriculum = dataclasses.replace(model_config, curriculum=True)
    total = budget.generator_steps
    if pair_snippets is not None:
        total = curriculum_steps(curriculum_stages(with_curriculum, step), pair_snippets, preset.batch_size,
                                 sub_epoch_steps)
    stages = len(curriculum_stages(model_config, step)) if model_config.curriculum else 1
    return dataclasses.replace(preset, curriculum_step=step, sub_epoch_steps=sub_epoch_steps,
                               max_sub_epochs=math.ceil(total / (sub_epoch_steps * stages)),
                               final_stage_sub_epochs=None, max_steps=total, epochs=None)


class PaperTables:
    """Runs the experiment of :mod:`seqmotion.experiments.paper_tables` in a work folder."""

    def __init__(self, data: str | Path, work: str | Path, budget: Budget, word_features: str = "minilm",
                 glove_dir: str | None = None, also: Sequence[tuple[str, str]] = ()) -> None:
        self.data = Path(data)
        self.work = Path(work)
        self.budget = budget
        self.word_features_kind = word_features
        self.glove_dir = glove_dir
        if not self.data.is_dir():
            raise InputError(f"--data folder not found: {self.data}")
        self._snippets: list[int] | None = None
        self.rows = dict(ROWS)
        self.extra_keys: list[str] = []
        for name, model in also:
            folder = pretrained.resolve_model_dir(model)
            key = "also_" + re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")
            if key in self.rows:
                raise InputError(f"--also names must be distinct, got {name!r} twice")
            self.rows[key] = Row(key, name, None, model_dir=str(folder))
            self.extra_keys.append(key)

    @property
    def evaluator_dir(self) -> Path:
        return self.work / "evaluator"

    @property
    def autoencoder_dir(self) -> Path:
        return self.work / "autoencoder"

    def run_dir(self, variant: str) -> Path:
        return self.work / "runs" / variant

    def train_evaluator(self) -> None:
        from seqmotion.evaluation.evaluator import EvaluatorConfig
        from seqmotion.evaluation.evaluator_trainer import train_evaluator
        from seqmotion.evaluation.word_features import build_word_features

        if _stage_done(self.evaluator_dir, "evaluator"):
            return
        config = train_preset("evaluator", self.budget.evaluator_preset)
        assert isinstance(config, EvaluatorTrainConfig)
        if self.budget.evaluator_epochs is not None:
            config = dataclasses.replace(config, epochs=self.budget.evaluator_epochs)
        log.info("training the evaluator into %s", self.evaluator_dir)
        train_evaluator(self.data, self.evaluator_dir, EvaluatorConfig.preset(self.budget.evaluator_preset), config,
                        build_word_features(self.word_features_kind, self.glove_dir))

    def train_autoencoder(self) -> None:
        from seqmotion.training.autoencoder_trainer import train_autoencoder

        if _stage_done(self.autoencoder_dir, "autoencoder"):
            return
        config = train_preset("autoencoder", self.budget.model_preset)
        assert isinstance(config, AutoencoderTrainConfig)
        if self.budget.autoencoder_steps is not None:
            config = dataclasses.replace(config, max_steps=self.budget.autoencoder_steps, epochs=None)
        log.info("training the shared autoencoder into %s", self.autoencoder_dir)
        train_autoencoder(self.data, self.autoencoder_dir, ModelConfig.preset(self.budget.model_preset), config)

    def train_variant(self, key: str) -> None:
        from seqmotion.training.generator_trainer import train_generator
        from seqmotion.training.run_folder import CACHE_DIR

        run = self.run_dir(key)
        if _stage_done(run, "generator"):
            return
        model_config = VARIANTS[key].model_config(self.budget.model_preset)
        if not (run / pretrained.AUTOENCODER_FILE).is_file():
            # The shared autoencoder, its normaliser and text cache: copied, so each folder is a
            # complete model that from_pretrained loads on its own.
            run.mkdir(parents=True, exist_ok=True)
            model_config.save(run / pretrained.MODEL_CONFIG_FILE)
            shutil.copy2(self.autoencoder_dir / pretrained.NORMALIZER_FILE, run / pretrained.NORMALIZER_FILE)
            cache = self.autoencoder_dir / CACHE_DIR
            if cache.is_dir():
                shutil.copytree(cache, run / CACHE_DIR, dirs_exist_ok=True)
            shutil.copy2(self.autoencoder_dir / pretrained.AUTOENCODER_FILE, run / pretrained.AUTOENCODER_FILE)
        log.info("training generator variant %s into %s", key, run)
        config = generator_train_config(self.budget, model_config, self._pair_snippets())
        train_generator(self.data, run, model_config, config)
        shared_cache = self.autoencoder_dir / CACHE_DIR
        if not shared_cache.is_dir() and (run / CACHE_DIR).is_dir():
            # The first variant encoded the corpus's texts; the others start from its cache.
            shutil.copytree(run / CACHE_DIR, shared_cache)

    def _pair_snippets(self) -> list[int]:
        """Curriculum length (max of the cropped A and B, in snippets) of every training pair."""
        from seqmotion.data.folders import load_split

        if self._snippets is None:
            unit = 4
            self._snippets = [max(sa.stop - sa.start, sb.stop - sb.start) // unit
                              for _, _, sa, sb in load_split(self.data, "train").cropped_pairs(unit)]
        return self._snippets

    # Evaluation ----------------------------------------------------------------------------

    def evaluate(self, row_keys: list[str]) -> dict[str, dict[str, Estimate]]:
        """Evaluate the rows whose result file is missing; return every requested row."""
        from seqmotion.data.folders import training_normalizer
        from seqmotion.evaluation.evaluator import load_evaluator
        from seqmotion.evaluation.protocol import EvaluatorEmbedder, ModelPairSource, Protocol, load_test_pairs
        from seqmotion.evaluation.word_features import build_word_features
        from seqmotion.model.generator import join_texts
        from seqmotion.model.text_cache import build_text_feature_cache
        from seqmotion.pipeline import SequentialMotionPipeline

        results_dir = self.work / "results"
        missing = [k for k in row_keys if not _row_current(results_dir / f"{k}.json", self._row_decoder(k))]
        if missing:
            words = build_word_features(self.word_features_kind, self.glove_dir)
            evaluator, normalizer, _ = load_evaluator(self.evaluator_dir, words.identifier)
            pairs = load_test_pairs(str(self.data), min_pairs=self.budget.protocol.batch_size)
            protocol = Protocol(pairs, EvaluatorEmbedder(evaluator, normalizer, words),
                                training_normalizer(self.data), self.budget.protocol)
            shared_text = None
            for key in missing:
                row = self.rows[key]
                started = time.perf_counter()
                if row.variant is None and row.model_dir is None:
                    result = protocol.evaluate_real()
                else:
                    run = Path(row.model_dir) if row.model_dir else self.run_dir(row.variant)
                    if shared_text is None:
                        # Every variant reads the same frozen text features: encode the test texts once.
                        shared_text = build_text_feature_cache(ModelConfig.load(run / pretrained.MODEL_CONFIG_FILE))
                        texts = sorted({t for p in pairs for t in (p.text_a, p.text_b)} | {"start"})
                        joined = sorted({join_texts(p.text_a, p.text_b) for p in pairs})
                        shared_text.precompute(texts, [*texts, *joined])
                    pipe = SequentialMotionPipeline.from_pretrained(run, device="cpu", text_features=shared_text)
                    source = ModelPairSource(pipe, row.options, batch=self.budget.protocol.generation_batch)
                    result = protocol.evaluate(source.generate)
                seconds = time.perf_counter() - started
                save_json(results_dir / f"{key}.json", {"row": key, "title": row.title, "budget": self.budget.name,
                                                         "model": row.model_dir, "decoder": self._row_decoder(key),
                                                         "seconds": round(seconds, 1),
                                                         "metrics": estimates_to_json(result)})
                log.info("evaluated %s in %.0f s", key, seconds)
        return {k: _load_row(results_dir / f"{k}.json") for k in row_keys}

    def _row_decoder(self, key: str) -> str | None:
        """SHA-256 of the refined decoder a row's model decodes with (None: the generator stage's own)."""
        row = self.rows[key]
        if row.variant is None and row.model_dir is None:
            return None
        run = Path(row.model_dir) if row.model_dir else self.run_dir(row.variant)
        decoder = run / pretrained.DECODER_FILE
        return file_sha256(decoder) if decoder.is_file() else None

    def run(self, out: Path) -> str:
        """Train what is missing, evaluate every row and write the Markdown report to ``out``."""
        started = time.perf_counter()
        self.train_evaluator()
        self.train_autoencoder()
        for key in VARIANTS:
            self.train_variant(key)
        rows = self.evaluate(list(self.rows))
        report = self.report(rows, time.perf_counter() - started)
        write_text(out, report)
        return report

    def report(self, rows: Mapping[str, Mapping[str, Estimate]], seconds: float) -> str:
        budget = self.budget
        lines = [
            "# Results: the paper's tables on the built-in corpus",
            "",
            f"Generated by `seqmotion experiments paper-tables --data {self.data} --budget {budget.name}`. "
            f"{self._compute_text(seconds)}",
            f"Budget `{budget.name}`: {self._budget_text()}. Every cell is the mean ± 95% confidence interval "
            f"(1.96·std/√R) over R = {budget.protocol.replications} replications, each regenerating the "
            "test pairs with a new seed. All methods share one autoencoder, one evaluator and the official "
            "per-segment decoding unless the row says otherwise.",
            "",
        ]
        for number, title, keys in TABLES:
            if number == "Table 2":
                keys = (*keys, *self.extra_keys)
            lines += [f"## {number}: {title}", "", format_table({self.rows[k].title: rows[k] for k in keys}), ""]
            lines += [f"The paper's {number} on BABEL-TEACH (other data and evaluator; for the direction of "
                      "each effect only):", "", _paper_table(number, keys), ""]
        if self.extra_keys:
            lines += ["Rows added with `--also` (models trained elsewhere): " + "; ".join(
                f"{self.rows[k].title}: `{self.rows[k].model_dir}`" for k in self.extra_keys) + ".", ""]
        lines += [_columns_text(), ""]
        return "\n".join(lines)

    def _budget_text(self) -> str:
        budget = self.budget
        if budget.generator_steps is None:
            return f"`{budget.model_preset}` sizes and the official recipes"
        record = self.run_dir("ours") / "train_generator.json"
        steps = load_json(record).get("steps", "?") if record.is_file() else "?"
        p = budget.protocol
        cap = budget.generator_steps // budget.generator_stages
        return (f"`{budget.model_preset}` model and evaluator sizes, autoencoder {budget.autoencoder_steps} steps, "
                f"every generator {steps} steps (one sub-epoch of at most {cap} steps per curriculum stage; "
                f"without the curriculum as many at full length), evaluator {budget.evaluator_epochs} epochs, "
                f"MultiModality over {p.mm_texts} texts × {p.mm_repeats} generations")

    def _compute_text(self, seconds: float) -> str:
        """What the whole experiment cost, from the stage records and per-row timings in the work folder."""
        stages = [(self.evaluator_dir, "evaluator"), (self.autoencoder_dir, "autoencoder"),
                  *((self.run_dir(k), "generator") for k in VARIANTS)]
        training = sum(load_json(f / f"train_{s}.json").get("wall_time_s", 0.0) for f, s in stages
                       if (f / f"train_{s}.json").is_file())
        evaluation = sum(json.loads(p.read_text()).get("seconds", 0.0) for p in (self.work / "results").glob("*.json"))
        return (f"Compute recorded in the work folder: training {training / 60:.0f} min, evaluation "
                f"{evaluation / 60:.0f} min (this invocation: {seconds / 60:.0f} min; finished stages and rows "
                "are reused).")


def _row_current(path: Path, decoder: str | None) -> bool:
    """A saved row is reused only if its model still decodes with the same decoder (rows saved
    before decoders could be refined carry no ``decoder`` and were the generator stage's own)."""
    return path.is_file() and json.loads(path.read_text()).get("decoder") == decoder


def _load_row(path: Path) -> dict[str, Estimate]:
    data = json.loads(path.read_text())
    return {key: Estimate(v["mean"], v["ci95"], v["replications"]) for key, v in data["metrics"].items()}


def _paper_table(number: str, keys: tuple[str, ...]) -> str:
    lines = ["| Method | " + " | ".join(PAPER_COLUMNS) + " |", "|---|" + "---|" * len(PAPER_COLUMNS)]
    for key in keys:
        values = PAPER_NUMBERS.get(f"{number}/{key}")
        if values is None:
            continue
        cells = ["—" if v is None else f"{v:.3f}" for v in values]
        lines.append(f"| {ROWS[key].title} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _columns_text() -> str:
    names = ", ".join(title for _, title in METRICS)
    return (f"Columns: {names}. ↑ higher is better, ↓ lower is better, → closer to the real motions is better. "
            "Transition is the paper's Transition Fluency (mean |x[b-1] - x[b]| over the 263 normalised features "
            "at the boundary b); PJ / AUJ are the peak and area of the max-joint jerk over 30 frames centred on "
            "the boundary (AUJ against the real pairs' mean jerk in those windows); Skating is the share of "
            "foot-contact frames (foot joint below 5 cm) where the foot slides faster than 0.5 m/s; Context is "
            "the share of second segments whose correct performance depends on the first (body state, 'the other "
            "hand') that the generated motion gets right, checked from the corpus's structured labels.")
