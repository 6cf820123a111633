"""ModelConfig: presets, validation, versioned JSON."""

from __future__ import annotations

import dataclasses
import json

import pytest

from seqmotion.errors import CheckpointError, InputError
from seqmotion.model import CONFIG_VERSION, PRESET_NAMES, ModelConfig


def test_paper_preset_has_the_papers_sizes() -> None:
    cfg = ModelConfig.preset("paper")
    assert (cfg.code_dim, cfg.hidden_dim, cfg.latent_dim, cfg.att_dim) == (512, 1024, 128, 512)
    assert (cfg.trans_layers, cfg.trans_heads, cfg.trans_ff_dim, cfg.text_hidden_dim) == (4, 4, 1024, 512)
    assert cfg.num_trans_tokens == 2 and cfg.max_snippets == 49
    assert (cfg.lambda_code, cfg.lambda_motion, cfg.lambda_kl, cfg.lambda_trans) == (1.0, 1.0, 0.01, 0.1)
    assert cfg == ModelConfig()


@pytest.mark.parametrize("name", PRESET_NAMES)
@pytest.mark.parametrize("mode", ["st2m", "t2m", "t2m_joint", "compulsion_code"])
def test_every_preset_and_mode_round_trips_through_json(name: str, mode: str) -> None:
    cfg = ModelConfig.preset(name, mode=mode)
    again = ModelConfig.from_json(cfg.to_json())
    assert again == cfg
    assert json.loads(cfg.to_json())["version"] == CONFIG_VERSION
    if mode != "st2m":
        assert not cfg.use_l2g and not cfg.use_transition_module and cfg.lambda_trans == 0.0


def test_save_and_load_file(tmp_path) -> None:
    cfg = dataclasses.replace(ModelConfig.preset("small"), num_trans_tokens=5, use_l2g=False)
    cfg.save(tmp_path / "config.json")
    assert ModelConfig.load(tmp_path / "config.json") == cfg
    with pytest.raises(CheckpointError, match="not found"):
        ModelConfig.load(tmp_path / "missing.json")


def test_unknown_missing_and_versioned_fields_are_reported() -> None:
    data = ModelConfig.preset("tiny").to_dict()
    with pytest.raises(CheckpointError, match=r"unknown field.*colour"):
        ModelConfig.from_dict({**data, "colour": "red"})
    partial = {k: v for k, v in data.items() if k != "hidden_dim"}
    with pytest.raises(CheckpointError, match=r"missing field.*hidden_dim"):
        ModelConfig.from_dict(partial)
    with pytest.raises(CheckpointError, match="version 99"):
        ModelConfig.from_dict({**data, "version": 99})
    with pytest.raises(CheckpointError, match="hidden_dim must be int"):
        ModelConfig.from_dict({**data, "hidden_dim": "1024"})
    with pytest.raises(CheckpointError, match="not valid JSON"):
        ModelConfig.from_json("{")


def test_a_config_saved_before_fusion_previous_words_loads_without_it() -> None:
    data = ModelConfig.preset("small").to_dict()
    del data["fusion_previous_words"]
    loaded = ModelConfig.from_dict(data)
    assert loaded == ModelConfig.preset("small") and loaded.fusion_previous_words is False
    on = dataclasses.replace(ModelConfig.preset("tiny"), fusion_previous_words=True)
    assert ModelConfig.from_json(on.to_json()).fusion_previous_words is True


def test_invalid_values_are_rejected() -> None:
    tiny = ModelConfig.preset("tiny")
    with pytest.raises(InputError, match="mode must be one of"):
        dataclasses.replace(tiny, mode="teach")
    with pytest.raises(InputError, match="positive"):
        dataclasses.replace(tiny, num_trans_tokens=0)
    with pytest.raises(InputError, match="divisible"):
        dataclasses.replace(tiny, trans_heads=3)
    with pytest.raises(InputError, match="use_l2g=False"):
        dataclasses.replace(tiny, mode="t2m")
    with pytest.raises(InputError, match="lambda_trans must be 0"):
        dataclasses.replace(ModelConfig.preset("tiny", mode="t2m_joint"), lambda_trans=0.1)
    with pytest.raises(InputError, match="unknown model preset"):
        ModelConfig.preset("huge")
    with pytest.raises(InputError, match="fusion_previous_words needs the L2G fusion"):
        dataclasses.replace(tiny, use_l2g=False, fusion_previous_words=True)
    with pytest.raises(InputError, match="fusion_previous_words needs the L2G fusion"):
        dataclasses.replace(ModelConfig.preset("tiny", mode="t2m"), fusion_previous_words=True)
    for weight, match in ((-1.0, ">= 0"), (101.0, r"\[0, 100\]")):
        with pytest.raises(InputError, match=match):
            dataclasses.replace(tiny, amplitude_root_weight=weight)
    # Floats given as ints (e.g. from hand-written JSON) are accepted and stored as floats.
    assert dataclasses.replace(tiny, lambda_kl=1).lambda_kl == 1.0


def test_derived_switches() -> None:
    tiny = ModelConfig.preset("tiny")
    assert tiny.start_code_source == "transition" and tiny.num_start_codes == 2 and tiny.uses_previous_text
    no_trans = dataclasses.replace(tiny, use_transition_module=False)
    assert no_trans.start_code_source == "mean_pose" and no_trans.num_start_codes == 1
    assert ModelConfig.preset("tiny", mode="compulsion_code").start_code_source == "previous_code"
    assert not dataclasses.replace(tiny, use_l2g=False).uses_previous_text
    glove = dataclasses.replace(tiny, local_text_encoder="glove", global_text_encoder="clip")
    assert (glove.token_feature_dim, glove.pos_dim, glove.sentence_feature_dim) == (300, 15, 512)
