"""The versioned-config base, the preset registry, the curriculum config and the one name for K."""

from __future__ import annotations

import dataclasses
import inspect
import json
from pathlib import Path
from types import MappingProxyType
from typing import Literal

import pytest

import seqmotion
from seqmotion.configs import VersionedConfig
from seqmotion.errors import CheckpointError, DataFormatError, InputError
from seqmotion.evaluation.evaluator import EvaluatorConfig
from seqmotion.experiments.paper_tables import BUDGETS
from seqmotion.model import PRESET_NAMES, ModelConfig
from seqmotion.model.transition import TransitionReasoner
from seqmotion.presets import MODEL_SIZE_FIELDS, PRESETS
from seqmotion.training.config import (
    STAGES,
    CurriculumConfig,
    GeneratorTrainConfig,
    StageTrainConfig,
    curriculum_config,
    curriculum_stages,
    train_preset,
)

ASSETS = Path(seqmotion.__file__).resolve().parent / "assets"


@dataclasses.dataclass(frozen=True)
class Sample(VersionedConfig):
    """A config of every field kind the base supports."""

    config_label = "sample config"
    config_version = 3
    load_error = DataFormatError
    added_field_defaults = MappingProxyType({"added": 7})

    count: int = 1
    scale: float = 0.5
    name: str = "a"
    flag: bool = False
    kind: Literal["x", "y"] = "x"
    limit: int | None = None
    added: int = 7

    def validate(self) -> None:
        if self.count > 10:
            raise InputError(f"count must be at most 10, got {self.count}")


# The base -----------------------------------------------------------------------------------


@pytest.mark.parametrize(("field", "value", "expected"), [
    ("count", "1", "int"), ("count", 1.0, "int"), ("count", True, "int"), ("count", None, "int"),
    ("scale", "0.5", "float"), ("scale", False, "float"), ("name", 3, "str"), ("flag", 1, "bool"),
    ("kind", "z", "one of x, y"), ("kind", 1, "one of x, y"), ("limit", "4", "int or None"),
])
def test_field_types_are_checked_by_name(field: str, value: object, expected: str) -> None:
    with pytest.raises(InputError, match=rf"sample config field {field} must be {expected}, got "):
        Sample(**{field: value})
    record = {**Sample().to_dict(), field: value}
    with pytest.raises(DataFormatError, match=rf"invalid sample config: .*{field} must be {expected}"):
        Sample.from_dict(record)


def test_ints_become_floats_and_nan_is_refused() -> None:
    assert Sample(scale=1).scale == 1.0 and isinstance(Sample(scale=1).scale, float)
    assert Sample(limit=None).limit is None and Sample(limit=3).limit == 3
    with pytest.raises(InputError, match="scale must be a finite number"):
        Sample(scale=float("inf"))


def test_record_version_unknown_missing_and_added_fields() -> None:
    record = Sample(count=4).to_dict()
    assert record["version"] == 3 and Sample.from_dict(record) == Sample(count=4)
    with pytest.raises(DataFormatError, match=r"version 2 is not supported by this seqmotion \(expected 3\)"):
        Sample.from_dict({**record, "version": 2})
    with pytest.raises(DataFormatError, match="version None"):
        Sample.from_dict({k: v for k, v in record.items() if k != "version"})
    with pytest.raises(DataFormatError, match=r"unknown field\(s\): colour, zeta"):
        Sample.from_dict({**record, "zeta": 1, "colour": "red"})
    with pytest.raises(DataFormatError, match=r"missing field\(s\): flag, name"):
        Sample.from_dict({k: v for k, v in record.items() if k not in ("name", "flag")})
    # A file written before ``added`` existed loads with the value that reproduces it.
    assert Sample.from_dict({k: v for k, v in record.items() if k != "added"}).added == 7
    with pytest.raises(DataFormatError, match="must be a JSON object, got list"):
        Sample.from_dict([record])
    with pytest.raises(DataFormatError, match="invalid sample config: count must be at most 10"):
        Sample.from_dict({**record, "count": 11})


def test_save_and_load_are_atomic_and_use_the_configs_error(tmp_path: Path) -> None:
    path = tmp_path / "sample.json"
    Sample(count=2, kind="y").save(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sample.json"]  # no temporary left
    assert json.loads(path.read_text())["kind"] == "y"
    assert Sample.load(path) == Sample(count=2, kind="y")
    with pytest.raises(DataFormatError, match="sample config not found"):
        Sample.load(tmp_path / "missing.json")
    path.write_text("{")
    with pytest.raises(DataFormatError, match="sample config is not valid JSON"):
        Sample.load(path)


def test_an_unsupported_field_type_is_a_programming_error() -> None:
    @dataclasses.dataclass(frozen=True)
    class Bad(VersionedConfig):
        sizes: tuple[int, ...] = (1,)

    with pytest.raises(TypeError, match=r"Bad.sizes: a config field must be"):
        Bad()


def test_every_saved_config_uses_the_base() -> None:
    for cls in (ModelConfig, EvaluatorConfig, StageTrainConfig, *(type(train_preset(s, "tiny")) for s in STAGES)):
        assert issubclass(cls, VersionedConfig)
        assert cls.load_error is CheckpointError


def test_the_shipped_configs_load() -> None:
    model = ModelConfig.load(ASSETS / "default" / "model_config.json")
    assert model.time_to_arrival == "remaining"  # written before that field existed
    for record in sorted(ASSETS.rglob("train_*.json")):
        config = StageTrainConfig.from_dict(json.loads(record.read_text())["train_config"])
        assert record.name == f"train_{config.stage}.json"
    evaluator = json.loads((ASSETS / "evaluator" / "evaluator_config.json").read_text())
    assert EvaluatorConfig.from_dict(evaluator["config"]) == EvaluatorConfig.small()


def test_training_records_name_their_stage_and_dispatch_on_it() -> None:
    record = train_preset("length", "tiny").to_dict()
    assert (record["version"], record["stage"]) == (1, "length")
    assert GeneratorTrainConfig.from_dict(record) == train_preset("length", "tiny")
    with pytest.raises(CheckpointError, match="unknown stage 'x'"):
        StageTrainConfig.from_dict({**record, "stage": "x"})
    generator = train_preset("generator", "tiny").to_dict()
    with pytest.raises(CheckpointError, match=r"length training config has unknown field\(s\): curriculum_step"):
        StageTrainConfig.from_dict({**generator, "stage": "length"})


# The preset registry ------------------------------------------------------------------------


def test_every_preset_fixes_every_part() -> None:
    assert PRESET_NAMES == tuple(PRESETS) == ("paper", "small", "tiny")
    for name, preset in PRESETS.items():
        assert set(preset.model) == set(MODEL_SIZE_FIELDS)
        assert set(preset.training) == set(STAGES)
        model = ModelConfig.preset(name)
        assert all(getattr(model, k) == v for k, v in preset.model.items())
        for stage in STAGES:
            config = train_preset(stage, name)
            assert all(getattr(config, k) == v for k, v in preset.training[stage].items())
        evaluator = EvaluatorConfig.preset(name)
        assert all(getattr(evaluator, k) == v for k, v in preset.evaluator.items())
        budget = BUDGETS[preset.budget_name]
        assert budget.model_preset == budget.evaluator_preset == name
    assert EvaluatorConfig.official() == EvaluatorConfig() == EvaluatorConfig.preset("paper")
    assert (EvaluatorConfig.small(), EvaluatorConfig.tiny()) == (EvaluatorConfig.preset("small"),
                                                                 EvaluatorConfig.preset("tiny"))
    assert list(BUDGETS) == ["cpu", "full", "tiny"]
    with pytest.raises(InputError, match="unknown evaluator preset 'huge'"):
        EvaluatorConfig.preset("huge")


def test_presets_change_sizes_never_switches() -> None:
    # Which variant a checkpoint is (mode, ablations, curriculum) must not depend on its preset.
    defaults = ModelConfig()
    for name in PRESET_NAMES:
        config = ModelConfig.preset(name)
        changed = {f.name for f in dataclasses.fields(config) if getattr(config, f.name) != getattr(defaults, f.name)}
        assert changed <= set(MODEL_SIZE_FIELDS)


# The curriculum config ----------------------------------------------------------------------


def test_curriculum_config_merges_the_model_rule_and_the_wall_time_caps() -> None:
    model = dataclasses.replace(ModelConfig.preset("tiny"), curriculum_max_sub_epochs=5, curriculum_patience=2,
                                curriculum_rise_tolerance=0.3, curriculum_min_stage_items=32)
    train = GeneratorTrainConfig(curriculum_step=20, max_sub_epochs=9, final_stage_sub_epochs=8, sub_epoch_steps=7)
    curriculum = curriculum_config(model, train)
    # The training config only ever shortens stages: both caps are bounded by the model's 5.
    assert curriculum == CurriculumConfig(stages=(10, 30, 49), max_sub_epochs=5, patience=2, rise_tolerance=0.3,
                                          final_stage_sub_epochs=5, min_stage_items=32, sub_epoch_steps=7)
    shorter = curriculum_config(model, dataclasses.replace(train, max_sub_epochs=2, final_stage_sub_epochs=None))
    assert [shorter.sub_epoch_cap(i) for i in range(3)] == [2, 2, 2]
    last_longer = curriculum_config(model, dataclasses.replace(train, max_sub_epochs=2, final_stage_sub_epochs=4))
    assert [last_longer.sub_epoch_cap(i) for i in range(3)] == [2, 2, 4]
    off = curriculum_config(dataclasses.replace(model, curriculum=False), train)
    assert off.stages == (49,) == curriculum_stages(dataclasses.replace(model, curriculum=False))
    uncapped = curriculum_config(model, GeneratorTrainConfig())
    assert (uncapped.max_sub_epochs, uncapped.final_stage_sub_epochs, uncapped.sub_epoch_steps) == (5, None, None)


def test_curriculum_config_refuses_impossible_schedules() -> None:
    with pytest.raises(InputError, match="ascending"):
        CurriculumConfig(stages=(10, 10), max_sub_epochs=1, patience=1, rise_tolerance=0.1)
    with pytest.raises(InputError, match="ascending"):
        CurriculumConfig(stages=(), max_sub_epochs=1, patience=1, rise_tolerance=0.1)
    with pytest.raises(InputError, match="patience"):
        CurriculumConfig(stages=(49,), max_sub_epochs=1, patience=0, rise_tolerance=0.1)


# One name for K -----------------------------------------------------------------------------


def test_k_is_num_trans_tokens_everywhere() -> None:
    assert "num_trans_tokens" in inspect.signature(TransitionReasoner).parameters
    reasoner = TransitionReasoner(16, num_trans_tokens=3, num_layers=1, num_heads=2, ff_dim=32, dropout=0.0,
                                  max_codes=49)
    assert reasoner.num_trans_tokens == 3 and tuple(reasoner.tokens.shape) == (3, 16)
    assert "num_trans_tokens" in {f.name for f in dataclasses.fields(ModelConfig)}
