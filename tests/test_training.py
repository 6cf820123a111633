"""Training: datasets, curriculum, the shared loop (resume, DDP), every stage and the CLI."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch

from model_fakes import FakeSentenceEncoder, FakeTokenEncoder, fake_cache
from seqmotion.cli import main
from seqmotion.data import (
    Caption,
    Segment,
    SequentialSample,
    load_mean_std,
    write_mean_std,
    write_sequential_sample,
    write_split,
)
from seqmotion.data.folders import crop_pair, detect_data_format, load_split, training_normalizer
from seqmotion.errors import InputError
from seqmotion.model import (
    FrozenTextFeatureCache,
    ModelConfig,
    MotionAutoencoder,
    SequentialMotionGenerator,
    decoder_refinement_loss,
)
from seqmotion.modelio.checkpoint import (
    file_sha256,
    load_json,
    load_metadata,
    load_weights,
    save_json,
    save_weights,
)
from seqmotion.modelio.pretrained import load_normalizer
from seqmotion.representation import compute_mean_std
from seqmotion.training.autoencoder_trainer import train_autoencoder
from seqmotion.training.config import (
    AutoencoderTrainConfig,
    CurriculumConfig,
    GeneratorTrainConfig,
    StageTrainConfig,
    curriculum_config,
    curriculum_stages,
    train_preset,
)
from seqmotion.training.datasets import (
    MotionStore,
    MotionWindowDataset,
    SegmentPairDataset,
    SingleSegmentDataset,
    TextLengthDataset,
    collate_pairs,
    collate_single_as_pairs,
)
from seqmotion.training.decoder_trainer import boundary_window_share, sequence_windows, train_decoder
from seqmotion.training.generator_trainer import (
    CurriculumState,
    text_feature_requests,
    train_generator,
)
from seqmotion.training.length_trainer import train_length

TESTS_DIR = Path(__file__).resolve().parent
TINY = ModelConfig.preset("tiny")

_CAPTIONS = (
    ("a person walks forward", "a/DET person/NOUN walk/VERB forward/ADV"),
    ("he sits down", "he/PRON sit/VERB down/ADV"),
    ("then waves with the left hand", "then/ADV wave/VERB with/ADP the/DET left/ADJ hand/NOUN"),
    ("someone jumps twice", "someone/PRON jump/VERB twice/ADV"),
    ("and turns around", "and/CCONJ turn/VERB around/ADV"),
)


def make_sequential_dataset(root: Path, num_sequences: int = 12, seed: int = 0) -> Path:
    """A small sequential dataset of smooth random motions, 8-80 frames per segment (2-20 snippets)."""
    rng = np.random.default_rng(seed)
    names: dict[str, list[str]] = {"train": [], "val": [], "test": []}
    train_features = []
    for i in range(num_sequences):
        split = "train" if i < 0.6 * num_sequences else "val" if i < 0.8 * num_sequences else "test"
        segments = []
        for _ in range(int(rng.integers(2, 4))):
            frames = int(rng.integers(8, 80))
            features = np.cumsum(rng.normal(scale=0.1, size=(frames, 263)), axis=0) + rng.normal(size=263)
            text, tokens = _CAPTIONS[int(rng.integers(len(_CAPTIONS)))]
            segments.append(Segment(features=features, caption=Caption(text, tuple(tokens.split()))))
            if split == "train":
                train_features.append(features)
        sample = SequentialSample(name=f"seq{i:03d}", segments=tuple(segments))
        write_sequential_sample(root, sample)
        names[split].append(sample.name)
    write_mean_std(root, *compute_mean_std(train_features))
    for split, split_names in names.items():
        write_split(root, split, split_names)
    return root


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    # Tiny models gain nothing from a second thread, and on a shared machine a waiting OpenMP
    # thread stalls every operation (10x slower steps were measured); restore torch's choice after.
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture(scope="session")
def small_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_sequential_dataset(tmp_path_factory.mktemp("seqdata"))


@pytest.fixture(scope="session")
def trained_autoencoder(small_data: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model folder with a tiny autoencoder trained on ``small_data`` (copy it before use)."""
    run = tmp_path_factory.mktemp("ae") / "run"
    train_autoencoder(small_data, run, TINY, train_preset("autoencoder", "tiny"))
    return run


def fresh_folder(trained: Path, target: Path) -> Path:
    """A copy of a folder holding only the autoencoder stage (no resume state)."""
    shutil.copytree(trained, target)
    shutil.rmtree(target / "state")
    return target


def tiny_generator_config(**changes) -> GeneratorTrainConfig:
    return dataclasses.replace(train_preset("generator", "tiny"), **changes)


def read_csv_rows(path: Path) -> list[dict[str, str]]:
    import csv

    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


# Datasets ------------------------------------------------------------------------------------


def test_crop_pair_removes_the_gap_away_from_the_boundary() -> None:
    a, b = crop_pair(23, 18)
    assert (a.start, a.stop) == (3, 23)  # A loses its first 3 frames and keeps its last
    assert (b.start, b.stop) == (0, 16)  # B keeps its first frame and loses its last 2
    long_a, long_b = crop_pair(203, 250, max_frames=196)
    assert (long_a.start, long_a.stop) == (7, 203)
    assert (long_b.start, long_b.stop) == (0, 196)


def test_pair_dataset_crops_normalises_and_sorts_by_longer_segment(small_data: Path) -> None:
    data = load_split(small_data, "train")
    normalizer = training_normalizer(small_data)
    before = [m.copy() for m in data.motions]
    dataset = SegmentPairDataset(data, normalizer)
    assert len(dataset) == len(data.adjacent_pairs())
    assert list(dataset.snippets) == sorted(dataset.snippets)
    a_index, b_index = data.adjacent_pairs()[0]
    for item in range(len(dataset)):
        first, second = dataset[item]
        assert first.motion.shape[0] % 4 == 0 and second.motion.shape[0] % 4 == 0
        assert max(first.motion.shape[0], second.motion.shape[0]) // 4 == dataset.snippets[item]
    raw_a, raw_b = data.motions[a_index], data.motions[b_index]
    expected_last_a = normalizer.normalize(raw_a[-1])
    expected_first_b = normalizer.normalize(raw_b[0])
    matches = [i for i in range(len(dataset))
               if np.allclose(dataset[i][0].motion[-1].numpy(), expected_last_a, atol=1e-5)
               and np.allclose(dataset[i][1].motion[0].numpy(), expected_first_b, atol=1e-5)]
    assert len(matches) == 1  # the boundary frames survive the crop, normalised
    first, second = dataset[matches[0]]
    assert first.motion.shape[0] == raw_a.shape[0] - raw_a.shape[0] % 4
    assert second.motion.shape[0] == raw_b.shape[0] - raw_b.shape[0] % 4
    for original, now in zip(before, data.motions, strict=True):
        np.testing.assert_array_equal(original, now)  # the loaded arrays are untouched


def test_other_side_pairs_can_be_repeated(corpus: Path, small_data: Path) -> None:
    data = load_split(corpus, "train")
    assert data.has_labels and len(data.references) == len(data.motions)
    normalizer = training_normalizer(corpus)
    flips = [(a, b) for a, b, _, _ in data.cropped_pairs() if data.references[b] == "other_hand"]
    assert flips  # the tiny corpus has a few
    plain = SegmentPairDataset(data, normalizer)
    repeated = SegmentPairDataset(data, normalizer, other_side_repeats=3)
    assert len(repeated) == len(plain) + 2 * len(flips)
    assert list(repeated.snippets) == sorted(repeated.snippets)
    texts = {(data.captions[a][0], data.captions[b][0]) for a, b in flips}
    counts = {pair: repeated.all_texts().count(pair) for pair in texts}
    assert all(count == 3 * plain.all_texts().count(pair) for pair, count in counts.items())
    with pytest.raises(InputError, match=">= 1"):
        SegmentPairDataset(data, normalizer, other_side_repeats=0)
    # Data without the built-in corpus's labels cannot say which pairs flip sides.
    unlabelled = load_split(small_data, "train")
    assert not unlabelled.has_labels
    with pytest.raises(InputError, match="labels"):
        SegmentPairDataset(unlabelled, training_normalizer(small_data), other_side_repeats=2)


def test_normaliser_divides_root_and_contact_std_once(small_data: Path) -> None:
    mean, std = load_mean_std(small_data)
    normalizer = training_normalizer(small_data)
    np.testing.assert_allclose(normalizer.mean, mean)
    np.testing.assert_allclose(normalizer.std[0:4], std[0:4] / 5, rtol=1e-6)
    np.testing.assert_allclose(normalizer.std[259:263], std[259:263] / 5, rtol=1e-6)
    np.testing.assert_allclose(normalizer.std[4:259], std[4:259], rtol=1e-6)


def test_window_dataset_enumerates_every_offset() -> None:
    rng = np.random.default_rng(1)
    motions = [rng.normal(size=(n, 263)).astype(np.float32) for n in (10, 5, 8, 12)]
    normalizer = training_normalizer_from(np.zeros(263), np.full(263, 2.0))
    dataset = MotionWindowDataset(MotionStore.build(motions, normalizer), window=8)
    assert len(dataset) == 3 + 0 + 1 + 5
    np.testing.assert_allclose(dataset[0].numpy(), motions[0][0:8] / 2)
    np.testing.assert_allclose(dataset[2].numpy(), motions[0][2:10] / 2)
    np.testing.assert_allclose(dataset[3].numpy(), motions[2] / 2)
    np.testing.assert_allclose(dataset[8].numpy(), motions[3][4:12] / 2)


def training_normalizer_from(mean: np.ndarray, std: np.ndarray):
    from seqmotion.representation import Normalizer

    return Normalizer(mean, std)


def test_curriculum_subsets_grow_with_the_snippet_limit(small_data: Path) -> None:
    dataset = SegmentPairDataset(load_split(small_data, "train"), training_normalizer(small_data))
    sizes = [len(dataset.subset_up_to(limit)) for limit in curriculum_stages(TINY, step=4)]
    assert sizes == sorted(sizes)
    assert sizes[0] < sizes[-1] == len(dataset)
    limit = 10
    subset = dataset.subset_up_to(limit)
    assert all(max(dataset[i][0].motion.shape[0], dataset[i][1].motion.shape[0]) <= 4 * limit for i in subset.indices)
    excluded = range(len(subset), len(dataset))
    assert all(max(dataset[i][0].motion.shape[0], dataset[i][1].motion.shape[0]) > 4 * limit for i in excluded)


def test_humanml3d_layout_gives_single_segments_and_lengths(corpus: Path) -> None:
    folder = corpus / "humanml3d"
    assert detect_data_format(folder) == "humanml3d"
    assert detect_data_format(corpus) == "sequential"
    data = load_split(folder, "train")
    assert all(len(sequence) == 1 for sequence in data.sequences)
    single = SingleSegmentDataset(data, training_normalizer(folder))
    assert len(single) == sum(len(c) for c in data.captions)
    batch = collate_single_as_pairs([single[i] for i in range(5)])
    assert len(batch.first.texts) == len(batch.second.texts) == 3  # the odd fifth item fills both halves
    assert batch.first.texts[2] == batch.second.texts[2] == single[4].text.text
    lengths = TextLengthDataset(data)
    counts = {n for _, n in lengths.items}
    assert min(counts) >= 1 and max(counts) <= 49
    with pytest.raises(Exception, match="sequential dataset"):
        SegmentPairDataset(data, training_normalizer(folder))


def test_collate_pairs_pads_each_half_to_its_longest(small_data: Path) -> None:
    dataset = SegmentPairDataset(load_split(small_data, "train"), training_normalizer(small_data))
    items = [dataset[0], dataset[len(dataset) - 1]]
    batch = collate_pairs(items)
    assert batch.first.motion.shape[1] == max(a.motion.shape[0] for a, _ in items)
    short = int(batch.first.lengths.argmin())
    assert torch.all(batch.first.motion[short, int(batch.first.lengths[short]):] == 0)
    assert batch.first.tagged_texts[0].count("/") >= 2


# Configs and the curriculum rule ------------------------------------------------------------


def test_train_configs_round_trip_and_reject_bad_values() -> None:
    for stage in ("autoencoder", "generator", "decoder", "length"):
        for preset in ("paper", "small", "tiny"):
            config = train_preset(stage, preset)
            assert StageTrainConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config
    paper_ae = train_preset("autoencoder", "paper")
    assert (paper_ae.window, paper_ae.batch_size, paper_ae.lr, paper_ae.epochs, paper_ae.grad_clip) == (
        24, 128, 1e-4, 270, None)
    paper_gen = train_preset("generator", "paper")
    assert (paper_gen.lr, paper_gen.batch_size, paper_gen.grad_clip, paper_gen.decoder_lr_scale) == (2e-4, 32, 0.5, 0.1)
    assert (paper_gen.curriculum_step, paper_gen.max_sub_epochs, paper_gen.sub_epoch_steps) == (1, None, None)
    with pytest.raises(Exception, match="window"):
        AutoencoderTrainConfig(window=10)
    with pytest.raises(Exception, match="batch_size"):
        GeneratorTrainConfig(batch_size="32")  # type: ignore[arg-type]


def test_curriculum_stages_follow_the_model_config() -> None:
    paper = ModelConfig.preset("paper")
    assert curriculum_stages(paper) == tuple(range(10, 50))
    assert curriculum_stages(paper, step=4) == (10, 14, 18, 22, 26, 30, 34, 38, 42, 46, 49)
    assert curriculum_stages(dataclasses.replace(paper, curriculum=False)) == (49,)
    assert curriculum_stages(dataclasses.replace(paper, curriculum_start_snippets=4), step=20) == (4, 24, 44, 49)


def run_rule(curriculum: CurriculumConfig, losses: list[float]) -> list[tuple[int, int]]:
    """(stage index, sub-epochs done in it) after each validation loss."""
    state, trace = CurriculumState(), []
    for loss in losses:
        state = state.after_validation(curriculum, loss)
        trace.append((state.stage_index, state.sub_epochs))
        if state.finished:
            break
    return trace


def test_early_stop_rule_patience_rise_and_sub_epoch_cap() -> None:
    curriculum = CurriculumConfig(stages=(10, 11, 12), max_sub_epochs=5, patience=3, rise_tolerance=0.1)
    # Patience: three sub-epochs after the minimum 0.90 without beating it end the stage.
    assert run_rule(curriculum, [1.0, 0.90, 0.95, 0.92, 0.91]) == [(0, 1), (0, 2), (0, 3), (0, 4), (1, 0)]
    # Rise: 0.62 is 0.12 above the minimum 0.50, at once.
    assert run_rule(curriculum, [1.0, 0.50, 0.62]) == [(0, 1), (0, 2), (1, 0)]
    # Cap: always improving, the stage still ends after max_sub_epochs.
    assert run_rule(curriculum, [1.0, 0.9, 0.8, 0.7, 0.6]) == [(0, 1), (0, 2), (0, 3), (0, 4), (1, 0)]
    # Each stage starts with a fresh minimum, and the last stage finishes the curriculum.
    state = CurriculumState()
    for loss in [0.5, 0.6, 0.6, 0.6, 5.0, 5.05, 5.09, 5.08, 0.1, 0.3]:
        state = state.after_validation(curriculum, loss)
    assert state.finished
    with pytest.raises(Exception, match="finished"):
        state.after_validation(curriculum, 0.1)


def test_curriculum_caps_come_from_the_training_preset() -> None:
    curriculum = curriculum_config(ModelConfig.preset("paper"), train_preset("generator", "paper"))
    assert (curriculum.max_sub_epochs, curriculum.patience, curriculum.rise_tolerance) == (50, 3, 0.1)
    assert curriculum.stages[0] == 10 and curriculum.stages[-1] == 49 and len(curriculum.stages) == 40
    capped = curriculum_config(TINY, tiny_generator_config(max_sub_epochs=2, curriculum_step=20))
    assert capped.max_sub_epochs == 2 and capped.stages == (10, 30, 49)
    longer = dataclasses.replace(train_preset("generator", "small"), final_stage_sub_epochs=10)
    small = curriculum_config(ModelConfig.preset("small"), longer)
    assert [small.sub_epoch_cap(i) for i in range(len(small.stages))] == [4] * 10 + [10]


def test_the_last_stage_can_run_longer_but_still_stops_early() -> None:
    curriculum = CurriculumConfig(stages=(10, 11), max_sub_epochs=2, patience=3, rise_tolerance=0.1,
                                  final_stage_sub_epochs=4)
    assert run_rule(curriculum, [1.0, 0.9, 0.8, 0.7, 0.6, 0.5]) == [(0, 1), (1, 0), (1, 1), (1, 2), (1, 3), (1, 0)]
    state = CurriculumState()
    for loss in [1.0, 0.9, 0.8, 0.7, 0.6, 0.5]:
        state = state.after_validation(curriculum, loss)
    assert state.finished
    # The rise rule still ends the long last stage at once.
    assert run_rule(curriculum, [1.0, 0.9, 0.5, 0.7])[-1] == (1, 0)


def test_a_generator_training_config_saved_before_final_stage_sub_epochs_loads() -> None:
    data = train_preset("generator", "small").to_dict()
    del data["final_stage_sub_epochs"], data["other_side_repeats"]
    loaded = StageTrainConfig.from_dict(data)
    assert loaded.final_stage_sub_epochs is None and loaded.max_sub_epochs == 4 and loaded.other_side_repeats == 1
    with pytest.raises(InputError, match="other_side_repeats"):
        GeneratorTrainConfig(other_side_repeats=0)


# The stages --------------------------------------------------------------------------------


def test_three_stages_write_the_model_folder(corpus: Path, tmp_path: Path) -> None:
    run = tmp_path / "model"
    ae = train_autoencoder(corpus, run, TINY, train_preset("autoencoder", "tiny"))
    cache = fake_cache(TINY)
    generator = train_generator(corpus, run, TINY, tiny_generator_config(epochs=3), text_features=cache)
    length = train_length(corpus, run, TINY, train_preset("length", "tiny"), text_features=cache)
    for name in ("model_config.json", "normalizer.safetensors", "autoencoder.safetensors", "generator.safetensors",
                 "length.safetensors", "train_autoencoder.json", "train_generator.json", "train_length.json"):
        assert (run / name).is_file(), name
    assert ModelConfig.load(run / "model_config.json") == TINY
    expected = training_normalizer(corpus)
    saved = load_normalizer(run)
    np.testing.assert_allclose(saved.mean, expected.mean)
    np.testing.assert_allclose(saved.std, expected.std)
    assert ae.steps == 20 and generator.steps > 0 and length.epochs == 2
    model = SequentialMotionGenerator(TINY)
    model.load_state_dict(load_weights(run / "generator.safetensors"))
    # The encoder is the stage-1 one, frozen; the decoder was fine-tuned.
    ae_weights = load_weights(run / "autoencoder.safetensors")
    assert torch.equal(model.autoencoder.encoder.conv1.weight, ae_weights["encoder.conv1.weight"])
    assert not torch.equal(model.autoencoder.decoder.out.weight, ae_weights["decoder.out.weight"])
    record = load_json(run / "train_generator.json")
    assert record["steps"] == generator.steps and record["train_config"]["stage"] == "generator"
    assert record["data"]["format"] == "sequential" and record["data"]["curriculum_stages"][-1] == 49
    assert np.isfinite(generator.metrics["val_loss"])


def test_generator_trains_with_repeated_other_side_pairs(corpus: Path, small_data: Path, trained_autoencoder: Path,
                                                        tmp_path: Path) -> None:
    run = tmp_path / "model"
    train_autoencoder(corpus, run, TINY, train_preset("autoencoder", "tiny"))
    config = tiny_generator_config(epochs=1, other_side_repeats=2)
    train_generator(corpus, run, TINY, config, text_features=fake_cache(TINY))
    record = load_json(run / "train_generator.json")
    plain = SegmentPairDataset(load_split(corpus, "train"), training_normalizer(corpus))
    assert record["train_config"]["other_side_repeats"] == 2
    assert record["data"]["train_items"] == len(plain) + 3  # the tiny corpus's 3 "other hand" pairs, twice
    with pytest.raises(InputError, match="labels"):
        train_generator(small_data, fresh_folder(trained_autoencoder, tmp_path / "unlabelled"), TINY, config,
                        text_features=fake_cache(TINY))


def test_t2m_baseline_trains_on_the_humanml3d_layout(corpus: Path, tmp_path: Path) -> None:
    folder = corpus / "humanml3d"
    t2m = ModelConfig.preset("tiny", mode="t2m")
    run = tmp_path / "t2m"
    train_autoencoder(folder, run, t2m, train_preset("autoencoder", "tiny"))
    result = train_generator(folder, run, t2m, tiny_generator_config(epochs=2), text_features=fake_cache(t2m))
    assert result.steps > 0 and (run / "generator.safetensors").is_file()
    assert load_json(run / "train_generator.json")["data"]["format"] == "humanml3d"
    with pytest.raises(Exception, match="HumanML3D folder of single segments"):
        train_generator(folder, tmp_path / "st2m", TINY, tiny_generator_config(), text_features=fake_cache(TINY))
    assert not load_split(folder, "train").has_labels
    with pytest.raises(InputError, match="--repeat-other-side needs sequential pairs"):
        train_generator(folder, run, t2m, tiny_generator_config(epochs=2, other_side_repeats=2),
                        text_features=fake_cache(t2m))


def test_autoencoder_loss_goes_down(small_data: Path, tmp_path: Path) -> None:
    config = dataclasses.replace(train_preset("autoencoder", "tiny"), max_steps=60, epochs=3, lr=3e-3)
    result = train_autoencoder(small_data, tmp_path / "run", TINY, config)
    store = MotionStore.build(load_split(small_data, "train").motions, training_normalizer(small_data))
    train_windows = MotionWindowDataset(store, config.window)
    windows = torch.stack([train_windows[i] for i in range(len(train_windows))])
    torch.manual_seed(config.seed)
    untrained = MotionAutoencoder(TINY).eval()
    with torch.no_grad():
        before = torch.nn.functional.l1_loss(untrained(windows).reconstruction, windows).item()
        after = torch.nn.functional.l1_loss(result.model.eval()(windows).reconstruction, windows).item()
    assert after < 0.8 * before


def test_generator_loss_goes_down(small_data: Path, trained_autoencoder: Path, tmp_path: Path) -> None:
    run = fresh_folder(trained_autoencoder, tmp_path / "run")
    (run / "model_config.json").unlink()  # the autoencoder does not depend on the curriculum switch
    config = dataclasses.replace(TINY, curriculum=False)
    train = tiny_generator_config(epochs=None, max_steps=20, max_sub_epochs=50, sub_epoch_steps=None, lr=3e-3)
    cache = fake_cache(config)
    result = train_generator(small_data, run, config, train, text_features=cache)
    assert result.steps >= 5
    pairs = SegmentPairDataset(load_split(small_data, "train"), training_normalizer(small_data))
    batch = collate_pairs([pairs[i] for i in range(len(pairs))])
    torch.manual_seed(train.seed)  # the trainer's initial weights
    untrained = SequentialMotionGenerator(config, cache)
    untrained.autoencoder.load_state_dict(load_weights(run / "autoencoder.safetensors"))

    def loss(model: SequentialMotionGenerator) -> float:
        model.eval()
        torch.manual_seed(5)
        with torch.no_grad():
            return model.forward_pair(batch.first, batch.second, teacher_forcing=True).loss.item()

    assert loss(result.model) < 0.8 * loss(untrained)


def test_resume_after_a_kill_equals_an_uninterrupted_run(small_data: Path, trained_autoencoder: Path,
                                                         tmp_path: Path) -> None:
    config = tiny_generator_config(epochs=None, max_steps=9, checkpoint_every=100)
    whole = fresh_folder(trained_autoencoder, tmp_path / "whole")
    train_generator(small_data, whole, TINY, config, text_features=fake_cache(TINY))
    killed = fresh_folder(trained_autoencoder, tmp_path / "killed")
    # Stop after 3 steps (in the middle of a sub-epoch), then run again with a fresh process state.
    first = train_generator(small_data, killed, TINY, dataclasses.replace(config, max_steps=3),
                            text_features=fake_cache(TINY))
    assert first.stop_reason == "max_steps" and first.steps == 3
    torch.manual_seed(1234)  # whatever the new process's RNG holds, the saved state wins
    resumed = train_generator(small_data, killed, TINY, config, text_features=fake_cache(TINY))
    assert resumed.steps == 9
    a = load_weights(whole / "generator.safetensors")
    b = load_weights(killed / "generator.safetensors")
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    # Validation saw the same models, and the cut sub-epoch's train_* means cover all of it.
    assert read_csv_rows(whole / "logs" / "generator_val.csv") == read_csv_rows(killed / "logs" / "generator_val.csv")


def test_the_last_stage_weight_average_is_what_is_saved_and_resumes_exactly(small_data: Path,
                                                                          trained_autoencoder: Path,
                                                                          tmp_path: Path, capsys) -> None:
    # Two stages (10 and 49 snippets); the last one runs 3 sub-epochs whatever its losses do.
    model = dataclasses.replace(TINY, curriculum_patience=10, curriculum_rise_tolerance=100.0)
    base = tiny_generator_config(epochs=None, curriculum_step=40, final_stage_sub_epochs=3, checkpoint_every=100)

    def train(name: str, **changes) -> tuple[int, dict[str, torch.Tensor]]:
        folder = fresh_folder(trained_autoencoder, tmp_path / name)
        result = train_generator(small_data, folder, model, dataclasses.replace(base, **changes),
                                 text_features=fake_cache(model))
        return result.steps, load_weights(folder / "generator.safetensors")

    steps_two, two = train("two", final_stage_sub_epochs=2)
    steps_three, three = train("three")
    assert steps_three > steps_two
    _, averaged = train("averaged", final_stage_average_from=2)
    floats = [key for key in three if three[key].is_floating_point()]
    assert any(not torch.equal(two[key], three[key]) for key in floats)
    for key in three:
        expected = (two[key] + three[key]) / 2 if key in floats else three[key]
        assert torch.allclose(averaged[key], expected, atol=1e-6), key
    # Killed in the middle of the last sub-epoch, after the first weights entered the mean.
    folder = fresh_folder(trained_autoencoder, tmp_path / "killed")
    config = dataclasses.replace(base, final_stage_average_from=2)
    first = train_generator(small_data, folder, model, dataclasses.replace(config, max_steps=steps_two + 1),
                            text_features=fake_cache(model))
    assert first.stop_reason == "max_steps"
    train_generator(small_data, folder, model, config, text_features=fake_cache(model))
    resumed = load_weights(folder / "generator.safetensors")
    for key in averaged:
        assert torch.equal(resumed[key], averaged[key]), key
    late = fresh_folder(trained_autoencoder, tmp_path / "late")
    before = sorted(path.name for path in late.rglob("*"))
    with pytest.raises(InputError, match="beyond the last stage's 3 sub-epochs"):
        train_generator(small_data, late, model, dataclasses.replace(base, final_stage_average_from=4),
                        text_features=fake_cache(model))
    assert sorted(path.name for path in late.rglob("*")) == before, "a refused run leaves the folder as it was"
    with pytest.raises(InputError, match="final_stage_average_from must be >= 1"):
        dataclasses.replace(base, final_stage_average_from=0)
    # The command line's option reaches the stage (the tiny preset's last stage runs 2 sub-epochs).
    code, _, err = run_cli(["train", "generator", "--data", str(small_data), "--preset", "tiny", "--out",
                            str(fresh_folder(trained_autoencoder, tmp_path / "cli")),
                            "--final-stage-average-from", "3"], capsys)
    assert_one_line_error(code, err, "--final-stage-average-from 3 is beyond the last stage's 2 sub-epochs")


def test_autoencoder_resume_mid_epoch_equals_uninterrupted(small_data: Path, tmp_path: Path) -> None:
    config = dataclasses.replace(train_preset("autoencoder", "tiny"), max_steps=12, checkpoint_every=100)
    whole = train_autoencoder(small_data, tmp_path / "whole", TINY, config)
    train_autoencoder(small_data, tmp_path / "killed", TINY, dataclasses.replace(config, max_steps=5))
    resumed = train_autoencoder(small_data, tmp_path / "killed", TINY, config)
    # The recorded means cover the whole run, the 5 steps before the kill included.
    train_means = {k: v for k, v in whole.metrics.items() if k.startswith("train_")}
    assert train_means and {k: resumed.metrics[k] for k in train_means} == pytest.approx(train_means, rel=1e-6)
    a = load_weights(tmp_path / "whole" / "autoencoder.safetensors")
    b = load_weights(tmp_path / "killed" / "autoencoder.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)
    # --no-resume starts over: the same 5-step run from scratch differs from the 12-step one.
    short = train_autoencoder(small_data, tmp_path / "killed", TINY, dataclasses.replace(config, max_steps=5),
                              resume=False)
    assert short.steps == 5
    assert not torch.equal(load_weights(short.weights)["decoder.out.weight"], a["decoder.out.weight"])


def test_curriculum_advances_and_can_be_switched_off(small_data: Path, trained_autoencoder: Path,
                                                     tmp_path: Path) -> None:
    pairs = SegmentPairDataset(load_split(small_data, "train"), training_normalizer(small_data))
    run = fresh_folder(trained_autoencoder, tmp_path / "on")
    config = tiny_generator_config(epochs=None, max_sub_epochs=1, curriculum_step=8)
    result = train_generator(small_data, run, TINY, config, text_features=fake_cache(TINY))
    assert result.stop_reason == "curriculum"
    rows = read_csv_rows(run / "logs" / "generator_val.csv")
    limits = [int(r["max_snippets"]) for r in rows]
    items = [int(r["train_items"]) for r in rows]
    assert limits == sorted(limits) and limits[-1] == 49 and len(set(limits)) >= 3
    assert items == [pairs.count_up_to(limit) for limit in limits]
    assert items[0] < items[-1] == len(pairs)

    no_curriculum = dataclasses.replace(TINY, curriculum=False)
    off = fresh_folder(trained_autoencoder, tmp_path / "off")
    (off / "model_config.json").unlink()
    train_generator(small_data, off, no_curriculum, tiny_generator_config(epochs=2),
                    text_features=fake_cache(no_curriculum))
    rows = read_csv_rows(off / "logs" / "generator_val.csv")
    assert [int(r["max_snippets"]) for r in rows] == [49, 49]
    assert all(int(r["train_items"]) == len(pairs) for r in rows)


class CountingSentenceEncoder(FakeSentenceEncoder):
    def __init__(self, dim: int) -> None:
        super().__init__(dim)
        self.calls = 0

    def encode_sentences(self, texts: list[str]) -> torch.Tensor:
        self.calls += 1
        return super().encode_sentences(texts)


class CountingTokenEncoder(FakeTokenEncoder):
    def __init__(self, dim: int) -> None:
        super().__init__(dim)
        self.calls = 0

    def encode_tokens(self, texts: list[str]) -> list[torch.Tensor]:
        self.calls += 1
        return super().encode_tokens(texts)


def counting_cache(config: ModelConfig, path: Path | None = None) -> FrozenTextFeatureCache:
    return FrozenTextFeatureCache(CountingSentenceEncoder(config.sentence_feature_dim),
                                  CountingTokenEncoder(config.token_feature_dim + config.pos_dim), path)


def test_text_features_are_encoded_once_per_unique_text(small_data: Path, trained_autoencoder: Path,
                                                        tmp_path: Path) -> None:
    run = fresh_folder(trained_autoencoder, tmp_path / "run")
    cache_file = run / "cache" / "text_features.safetensors"
    cache = counting_cache(TINY, cache_file)
    result = train_generator(small_data, run, TINY, tiny_generator_config(epochs=4), text_features=cache)
    assert result.steps >= 4
    sentences, tokens = cache.sentence_encoder, cache.token_encoder
    # One batched call each, before the first step; training and validation only read the cache.
    assert sentences.calls == 1 and tokens.calls == 1
    assert len(tokens.encoded) == len(set(tokens.encoded)) == len(_CAPTIONS)
    texts = {t for pair in SegmentPairDataset(load_split(small_data, "train"), training_normalizer(small_data))
             .all_texts() for t in pair}
    assert {t.text for t in texts} <= set(tokens.encoded)
    assert "start" in sentences.encoded and len(sentences.encoded) == len(set(sentences.encoded))
    # A later stage (or a resumed run) finds everything in the model folder's cache file.
    later = counting_cache(TINY, cache_file)
    train_length(small_data, run, TINY, train_preset("length", "tiny"), text_features=later)
    assert later.token_encoder.calls == 0 and later.sentence_encoder.calls == 0


def test_text_requests_depend_on_the_mode() -> None:
    from seqmotion.data.folders import SegmentText

    pairs = [(SegmentText("walk", "walk/VERB"), SegmentText("sit", "sit/VERB"))]
    assert text_feature_requests(TINY, pairs) == (["start", "walk"], ["sit", "walk"])
    assert text_feature_requests(ModelConfig.preset("tiny", "t2m"), pairs) == ([], ["sit", "walk"])
    assert text_feature_requests(ModelConfig.preset("tiny", "t2m_joint"), pairs) == ([], ["walk, sit"])
    # The previous text's words: "start" (the first segment) and A, untagged.
    extended = dataclasses.replace(dataclasses.replace(TINY, local_text_encoder="glove"), fusion_previous_words=True)
    assert text_feature_requests(extended, pairs) == (["start", "walk"], ["sit/VERB", "start", "walk", "walk/VERB"])


_DDP_SCRIPT = """
import dataclasses, sys
from pathlib import Path
sys.path.insert(0, {tests!r})
from model_fakes import fake_cache
from seqmotion.model import ModelConfig
from seqmotion.modelio.checkpoint import save_weights
from seqmotion.training.config import train_preset
from seqmotion.training.distributed import setup_runtime, teardown_runtime
from seqmotion.training.decoder_trainer import train_decoder
from seqmotion.training.generator_trainer import train_generator

runtime = setup_runtime("cpu")
config = ModelConfig.preset("tiny")
train = dataclasses.replace(train_preset("generator", "tiny"), epochs=3)
result = train_generator({data!r}, {run!r}, config, train, runtime=runtime, text_features=fake_cache(config))
save_weights(Path({out!r}) / f"rank{{runtime.rank}}.safetensors", result.model.state_dict())
print("world", runtime.world_size, "rank", runtime.rank, "steps", result.steps)
refined = train_decoder({data!r}, {run!r}, config, train_preset("decoder", "tiny"), runtime=runtime,
                        text_features=fake_cache(config))
decoder = refined.model.generator.autoencoder.decoder
save_weights(Path({out!r}) / f"decoder_rank{{runtime.rank}}.safetensors", decoder.state_dict())
teardown_runtime(runtime)
"""


def test_torchrun_ddp_on_two_cpu_processes_keeps_ranks_identical(small_data: Path, trained_autoencoder: Path,
                                                                  tmp_path: Path) -> None:
    run = fresh_folder(trained_autoencoder, tmp_path / "run")
    out = tmp_path / "out"
    out.mkdir()
    script = tmp_path / "ddp_train.py"
    script.write_text(textwrap.dedent(_DDP_SCRIPT.format(tests=str(TESTS_DIR), data=str(small_data), run=str(run),
                                                        out=str(out))))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    completed = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", str(script)],
        capture_output=True, text=True, timeout=120, env=env, check=False,
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    assert "world 2 rank 0" in completed.stdout and "world 2 rank 1" in completed.stdout
    rank0, rank1 = load_weights(out / "rank0.safetensors"), load_weights(out / "rank1.safetensors")
    for key in rank0:
        assert torch.equal(rank0[key], rank1[key]), key
    written = load_weights(run / "generator.safetensors")  # rank 0's file
    assert all(torch.equal(written[k], rank0[k]) for k in rank0)
    assert not torch.equal(written["vae.generator.init_proj.weight"],
                           SequentialMotionGenerator(TINY).state_dict()["vae.generator.init_proj.weight"])
    # The decoder stage runs data-parallel too: both ranks end with the decoder rank 0 wrote.
    decoders = [load_weights(out / f"decoder_rank{rank}.safetensors") for rank in (0, 1)]
    written = load_weights(run / "decoder.safetensors")
    assert all(torch.equal(decoders[0][k], decoders[1][k]) and torch.equal(decoders[0][k], written[k]) for k in written)
    assert not torch.equal(written["out.weight"], rank0["autoencoder.decoder.out.weight"])


# Command line ------------------------------------------------------------------------------


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_one_line_error(code: int, err: str, fragment: str) -> None:
    assert code == 2
    lines = [line for line in err.splitlines() if line.startswith("seqmotion train: error:")]
    assert len(lines) == 1 and fragment in lines[0], err


def test_cli_trains_the_autoencoder_and_records_the_command(small_data: Path, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "cli"
    code, out, _ = run_cli(["train", "autoencoder", "--data", str(small_data), "--preset", "tiny", "--out", str(run),
                            "--max-steps", "4", "--seed", "3", "--device", "cpu"], capsys)
    assert code == 0 and "autoencoder: 4 steps" in out
    record = load_json(run / "train_autoencoder.json")
    assert record["steps"] == 4 and record["train_config"]["seed"] == 3
    assert record["command"].startswith("seqmotion train autoencoder --data ") and "--max-steps 4" in record["command"]
    assert ModelConfig.load(run / "model_config.json") == TINY

    extended = tmp_path / "extended"
    code, _, _ = run_cli(["train", "autoencoder", "--data", str(small_data), "--preset", "tiny", "--out", str(extended),
                          "--max-steps", "2", "--device", "cpu", "--fusion-previous-words"], capsys)
    assert code == 0 and ModelConfig.load(extended / "model_config.json").fusion_previous_words
    assert load_json(extended / "train_autoencoder.json")["command"].endswith("--fusion-previous-words")


def test_cli_errors_are_one_line_exit_2(small_data: Path, corpus: Path, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    base = ["train", "autoencoder", "--preset", "tiny", "--max-steps", "2"]
    code, _, err = run_cli([*base, "--data", str(tmp_path / "missing"), "--out", str(tmp_path / "a")], capsys)
    assert_one_line_error(code, err, "not found")

    no_val = tmp_path / "no_val"
    shutil.copytree(small_data, no_val)
    (no_val / "val.txt").unlink()
    code, _, err = run_cli([*base, "--data", str(no_val), "--out", str(tmp_path / "b")], capsys)
    assert_one_line_error(code, err, "'val'")

    code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(tmp_path / "c"), "--preset", "huge"], capsys)
    assert_one_line_error(code, err, "huge")

    run = tmp_path / "d"
    assert run_cli([*base, "--data", str(small_data), "--out", str(run)], capsys)[0] == 0
    code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(run), "--no-l2g"], capsys)
    assert_one_line_error(code, err, "use_l2g: True -> False")
    code, _, err = run_cli(["train", "autoencoder", "--data", str(small_data), "--out", str(run), "--preset", "small"],
                           capsys)
    assert_one_line_error(code, err, "another config")

    code, _, err = run_cli(["train", "generator", "--data", str(small_data), "--preset", "tiny",
                            "--out", str(tmp_path / "e")], capsys)
    assert_one_line_error(code, err, "train the autoencoder")

    code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(tmp_path / "f"), "--mode", "t2m",
                            "--trans-tokens", "3"], capsys)
    assert_one_line_error(code, err, "--trans-tokens")
    code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(tmp_path / "g"), "--mode", "t2m_joint",
                            "--lambda-trans", "0.5"], capsys)
    assert_one_line_error(code, err, "lambda_trans")
    code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(tmp_path / "g2"), "--no-l2g",
                            "--fusion-previous-words"], capsys)
    assert_one_line_error(code, err, "--fusion-previous-words needs the L2G fusion")
    code, _, err = run_cli(["train", "evaluator", "--data", str(small_data), "--preset", "tiny",
                            "--out", str(tmp_path / "g3"), "--fusion-previous-words"], capsys)
    assert_one_line_error(code, err, "only apply to the model stages")
    code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(tmp_path / "g4"),
                            "--repeat-other-side", "2"], capsys)
    assert_one_line_error(code, err, "only applies to the generator stage")
    code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(tmp_path / "g5"),
                            "--final-stage-sub-epochs", "10"], capsys)
    assert_one_line_error(code, err, "--final-stage-sub-epochs only applies to the generator stage")
    code, _, err = run_cli(["train", "length", "--data", str(small_data), "--preset", "tiny",
                            "--out", str(tmp_path / "g5b"), "--init-from", "default"], capsys)
    assert_one_line_error(code, err, "--init-from only applies to the autoencoder and generator stages")
    code, _, err = run_cli(["train", "generator", "--data", str(small_data), "--preset", "tiny",
                            "--out", str(tmp_path / "g5c"), "--init-from", str(tmp_path / "nowhere")], capsys)
    assert_one_line_error(code, err, "model folder not found")
    code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(tmp_path / "g6"),
                            "--posterior-travel-scale", "0.5"], capsys)
    assert_one_line_error(code, err, "posterior_travel_scale must be in [1, 10]")
    code, _, err = run_cli(["train", "evaluator", "--data", str(small_data), "--preset", "tiny",
                            "--out", str(tmp_path / "g7"), "--posterior-travel-scale", "2"], capsys)
    assert_one_line_error(code, err, "only apply to the model stages")
    if not torch.cuda.is_available():
        code, _, err = run_cli([*base, "--data", str(small_data), "--out", str(tmp_path / "h"), "--device", "cuda"],
                               capsys)
        assert_one_line_error(code, err, "CUDA is not available")

    hml_run = tmp_path / "hml"
    assert run_cli([*base, "--data", str(corpus / "humanml3d"), "--out", str(hml_run)], capsys)[0] == 0
    code, _, err = run_cli(["train", "generator", "--preset", "tiny", "--data", str(corpus / "humanml3d"),
                            "--out", str(hml_run)], capsys)
    assert_one_line_error(code, err, "--mode t2m")


# The optional decoder refinement stage ------------------------------------------------------


def test_decoder_refinement_loss_scores_flicker_that_l1_reconstruction_misses() -> None:
    still = torch.zeros(2, 8, 3)
    flicker = still.clone()
    flicker[:, 1::2] = 0.1  # every other frame off by 0.1
    offset = still + 0.05  # the same error every frame: no flicker
    a = decoder_refinement_loss(still, flicker, lambda_velocity=2.0)
    b = decoder_refinement_loss(still, offset, lambda_velocity=2.0)
    assert a.reconstruction.item() == pytest.approx(0.05) and b.reconstruction.item() == pytest.approx(0.05)
    assert a.velocity.item() == pytest.approx(0.1) and b.velocity.item() == pytest.approx(0.0, abs=1e-7)
    assert a.total.item() == pytest.approx(0.05 + 2 * 0.1)
    assert set(a.as_floats()) == {"decoder_total", "decoder_reconstruction", "decoder_velocity", "decoder_root_path"}
    # The root path term (the 3 root velocity channels here) is weighted in only when asked for.
    c = decoder_refinement_loss(still, offset, lambda_velocity=2.0, lambda_root_path=3.0)
    assert c.root_path.item() > 0 and c.total.item() == pytest.approx(b.total.item() + 3 * c.root_path.item())
    with pytest.raises(InputError, match="windows"):
        decoder_refinement_loss(still[:, :1], still[:, :1], 1.0)


def test_sequence_windows_cross_text_boundaries(small_data: Path) -> None:
    data = load_split(small_data, "train")
    normalizer = training_normalizer(small_data)
    windows = sequence_windows(data, normalizer, 8)
    lengths = [sum(len(data.motions[i]) for i in members) for members in data.sequences]
    assert len(windows) == sum(max(n - 8 + 1, 0) for n in lengths)
    # The window that starts 4 frames before the first sequence's first boundary holds both segments.
    first, second = (data.motions[i] for i in data.sequences[0][:2])
    boundary = len(first)
    expected = normalizer.normalize(np.concatenate([first[boundary - 4:], second[:4]]))
    np.testing.assert_allclose(windows[boundary - 4].numpy(), expected, rtol=1e-6, atol=1e-6)
    # Counted by brute force: a window crosses a boundary when it holds both of its frames.
    crossing = 0
    for members in data.sequences:
        ends = np.cumsum([len(data.motions[i]) for i in members])
        crossing += sum(any(start < b < start + 8 for b in ends[:-1]) for start in range(ends[-1] - 8 + 1))
    assert boundary_window_share(data, 8) == pytest.approx(crossing / len(windows))
    assert 0 < boundary_window_share(data, 8) < boundary_window_share(data, 24) <= 1


@pytest.fixture(scope="session")
def trained_generator(small_data: Path, trained_autoencoder: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model folder with a tiny autoencoder and generator (copy it before use)."""
    run = fresh_folder(trained_autoencoder, tmp_path_factory.mktemp("gen") / "run")
    train_generator(small_data, run, TINY, tiny_generator_config(epochs=1), text_features=fake_cache(TINY))
    return run


def test_decoder_stage_refines_only_the_decoder_and_the_pipeline_loads_it(small_data: Path, trained_generator: Path,
                                                                           tmp_path: Path) -> None:
    from seqmotion.pipeline import SequentialMotionPipeline

    run = tmp_path / "run"
    shutil.copytree(trained_generator, run)
    generator = load_weights(run / "generator.safetensors")
    result = train_decoder(small_data, run, TINY, train_preset("decoder", "tiny"), text_features=fake_cache(TINY))
    assert result.steps == 6 and result.stop_reason == "max_steps"
    assert load_weights(run / "generator.safetensors").keys() == generator.keys()  # untouched
    refined = load_weights(run / "decoder.safetensors")
    assert refined.keys() == {k.removeprefix("autoencoder.decoder.") for k in generator
                              if k.startswith("autoencoder.decoder.")}
    assert not torch.equal(refined["out.weight"], generator["autoencoder.decoder.out.weight"])
    assert load_metadata(run / "decoder.safetensors")["generator_sha256"] == file_sha256(run / "generator.safetensors")
    record = load_json(run / "train_decoder.json")
    assert record["train_config"]["stage"] == "decoder" and record["data"]["train_windows"] > 0
    # The tiny preset, like small, also decodes the generator's own codes of training pairs.
    assert record["data"]["train_pairs"] > 0 and "val_generated_total" in record["final_metrics"]
    assert record["final_metrics"]["val_loss"] > record["final_metrics"]["val_real_reconstruction"]

    pipe = SequentialMotionPipeline.from_pretrained(run, device="cpu", text_features=fake_cache(TINY))
    decoder = pipe.model.autoencoder.decoder.state_dict()
    assert all(torch.equal(decoder[k], refined[k]) for k in refined)
    # The encoder, hence the meaning of every snippet code, is the generator's.
    encoder = pipe.model.autoencoder.encoder.state_dict()
    assert all(torch.equal(encoder[k], generator[f"autoencoder.encoder.{k}"]) for k in encoder)
    # refined_decoder=False: the generator stage's decoder, the paper's model.
    paper = SequentialMotionPipeline.from_pretrained(run, device="cpu", text_features=fake_cache(TINY),
                                                     refined_decoder=False)
    own = paper.model.autoencoder.decoder.state_dict()
    assert all(torch.equal(own[k], generator[f"autoencoder.decoder.{k}"]) for k in own)


def test_a_refined_decoder_is_never_paired_with_a_retrained_generator(small_data: Path, trained_generator: Path,
                                                                      tmp_path: Path) -> None:
    from seqmotion.errors import CheckpointError
    from seqmotion.pipeline import SequentialMotionPipeline

    run = tmp_path / "run"
    shutil.copytree(trained_generator, run)
    config = dataclasses.replace(train_preset("decoder", "tiny"), max_steps=3)
    train_decoder(small_data, run, TINY, config, text_features=fake_cache(TINY))
    # "Retrain" the generator: its file changes while the refinement's resume state is still there.
    weights = load_weights(run / "generator.safetensors")
    weights["autoencoder.decoder.out.bias"] = weights["autoencoder.decoder.out.bias"] + 1.0
    save_weights(run / "generator.safetensors", weights)
    with pytest.raises(CheckpointError, match="train decoder"):
        SequentialMotionPipeline.from_pretrained(run, device="cpu", text_features=fake_cache(TINY))
    SequentialMotionPipeline.from_pretrained(run, device="cpu", text_features=fake_cache(TINY), refined_decoder=False)
    with pytest.raises(InputError, match="--no-resume"):
        train_decoder(small_data, run, TINY, config, text_features=fake_cache(TINY))
    train_decoder(small_data, run, TINY, config, resume=False, text_features=fake_cache(TINY))
    SequentialMotionPipeline.from_pretrained(run, device="cpu", text_features=fake_cache(TINY))  # pairs again


def test_an_unfinished_or_unlabelled_refinement_is_refused(small_data: Path, trained_generator: Path,
                                                            tmp_path: Path) -> None:
    from seqmotion.errors import CheckpointError
    from seqmotion.pipeline import SequentialMotionPipeline

    run = tmp_path / "run"
    shutil.copytree(trained_generator, run)
    train_decoder(small_data, run, TINY, train_preset("decoder", "tiny"), text_features=fake_cache(TINY))

    def load() -> SequentialMotionPipeline:
        return SequentialMotionPipeline.from_pretrained(run, device="cpu", text_features=fake_cache(TINY))

    assert load().refined_decoder
    record = load_json(run / "train_decoder.json")
    save_json(run / "train_decoder.json", {k: v for k, v in record.items() if k != "stop_reason"})  # as if killed
    with pytest.raises(CheckpointError, match="has not finished"):
        load()
    save_json(run / "train_decoder.json", record)
    refined = load_weights(run / "decoder.safetensors")
    save_weights(run / "decoder.safetensors", refined)  # no metadata
    with pytest.raises(CheckpointError, match="generator_sha256"):
        load()
    label = {"generator_sha256": file_sha256(run / "generator.safetensors")}
    save_weights(run / "decoder.safetensors", {**refined, "out.weight": refined["out.weight"][:, :3]}, label)
    with pytest.raises(CheckpointError, match=r"out\.weight has shape"):
        load()
    save_weights(run / "decoder.safetensors", refined, label)
    assert load().refined_decoder
    # Deleting a stale refinement does not let its resume state come back under the new generator's hash.
    (run / "decoder.safetensors").unlink()
    assert not load().refined_decoder
    with pytest.raises(InputError, match="--no-resume"):
        train_decoder(small_data, run, TINY, train_preset("decoder", "tiny"), text_features=fake_cache(TINY))


def test_decoder_resume_after_a_kill_equals_an_uninterrupted_run(small_data: Path, trained_generator: Path,
                                                                 tmp_path: Path) -> None:
    config = dataclasses.replace(train_preset("decoder", "tiny"), max_steps=7, checkpoint_every=100)
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    shutil.copytree(trained_generator, whole)
    shutil.copytree(trained_generator, killed)
    train_decoder(small_data, whole, TINY, config, text_features=fake_cache(TINY))
    train_decoder(small_data, killed, TINY, dataclasses.replace(config, max_steps=3), text_features=fake_cache(TINY))
    cut = load_weights(killed / "decoder.safetensors")
    assert train_decoder(small_data, killed, TINY, config, text_features=fake_cache(TINY)).steps == 7
    a, b = load_weights(whole / "decoder.safetensors"), load_weights(killed / "decoder.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(cut["out.weight"], b["out.weight"])
    # It went on from step 3 (a restart would have logged steps 2 and 4 a second time).
    steps = [int(row["step"]) for row in read_csv_rows(killed / "logs" / "decoder_train.csv")]
    assert steps == [int(row["step"]) for row in read_csv_rows(whole / "logs" / "decoder_train.csv")]
    # The encoder, frozen, is the generator's throughout.
    state = torch.load(killed / "state" / "decoder_latest.pt", weights_only=True)
    generator = load_weights(killed / "generator.safetensors")
    prefix = "generator.autoencoder.encoder."
    encoder = {k.removeprefix(prefix): v for k, v in state["model"].items() if k.startswith(prefix)}
    assert encoder and all(torch.equal(v, generator[f"autoencoder.encoder.{k}"]) for k, v in encoder.items())


def test_decoder_stage_needs_a_trained_generator(small_data: Path, trained_autoencoder: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    run = fresh_folder(trained_autoencoder, tmp_path / "run")
    code, _, err = run_cli(["train", "decoder", "--data", str(small_data), "--preset", "tiny", "--out", str(run)],
                           capsys)
    assert_one_line_error(code, err, "train the generator stage first")
    code, _, err = run_cli(["train", "generator", "--data", str(small_data), "--preset", "tiny", "--out", str(run),
                            "--lambda-velocity", "2"], capsys)
    assert_one_line_error(code, err, "--lambda-velocity only applies to the decoder stage")
    with pytest.raises(InputError, match="lambda_velocity"):
        dataclasses.replace(train_preset("decoder", "tiny"), lambda_velocity=-1.0)


def test_cli_refines_the_decoder_and_records_the_command(small_data: Path, trained_generator: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    shutil.copytree(trained_generator, run)
    code, out, _ = run_cli(["train", "decoder", "--data", str(small_data), "--preset", "tiny", "--out", str(run),
                            "--lambda-velocity", "0.5", "--device", "cpu"], capsys)
    assert code == 0 and "decoder: 6 steps" in out
    record = load_json(run / "train_decoder.json")
    assert record["train_config"]["lambda_velocity"] == 0.5 and "--lambda-velocity 0.5" in record["command"]
    # --generated-weight 0: real motion's codes only (no pairs, no text features needed).
    code, out, _ = run_cli(["train", "decoder", "--data", str(small_data), "--preset", "tiny", "--out", str(run),
                            "--generated-weight", "0", "--no-resume", "--device", "cpu"], capsys)
    record = load_json(run / "train_decoder.json")
    assert code == 0 and record["train_config"]["generated_weight"] == 0.0
    assert "train_pairs" not in record["data"] and "val_generated_total" not in record["final_metrics"]


def test_a_resumed_run_logs_every_step_once(small_data: Path, tmp_path: Path) -> None:
    config = dataclasses.replace(train_preset("autoencoder", "tiny"), max_steps=12, checkpoint_every=100,
                                 log_every=1)
    run = tmp_path / "killed"
    train_autoencoder(small_data, run, TINY, dataclasses.replace(config, max_steps=8))
    log_file = run / "logs" / "autoencoder_train.csv"
    rows = read_csv_rows(log_file)
    # What a kill after step 10 leaves: rows for steps 9 and 10, a resume state at step 8.
    with log_file.open("a", encoding="utf-8") as handle:
        for step in (9, 10):
            handle.write(",".join(str(step) if c == "step" else rows[-1][c] for c in rows[0]) + "\r\n")
    train_autoencoder(small_data, run, TINY, config)
    steps = [int(r["step"]) for r in read_csv_rows(log_file)]
    assert steps == list(range(1, 13))


def test_resuming_with_another_recipe_is_refused_but_a_longer_run_is_not(small_data: Path, tmp_path: Path) -> None:
    from seqmotion.errors import CheckpointError

    config = dataclasses.replace(train_preset("autoencoder", "tiny"), max_steps=3, checkpoint_every=100)
    run = tmp_path / "run"
    train_autoencoder(small_data, run, TINY, config)
    with pytest.raises(CheckpointError, match=r"lr: 0\.001 -> 0\.01"):
        train_autoencoder(small_data, run, TINY, dataclasses.replace(config, max_steps=6, lr=0.01))
    assert train_autoencoder(small_data, run, TINY, dataclasses.replace(config, max_steps=6, log_every=1)).steps == 6


def test_official_curriculum_skips_small_stages_and_validates_on_the_posterior(
        small_data: Path, trained_autoencoder: Path, tmp_path: Path) -> None:
    pairs = SegmentPairDataset(load_split(small_data, "train"), training_normalizer(small_data))
    val_pairs = SegmentPairDataset(load_split(small_data, "val"), training_normalizer(small_data))
    stages = curriculum_stages(TINY, 8)
    threshold = 2
    first_kept = next(s for s in stages if min(pairs.count_up_to(s), val_pairs.count_up_to(s)) >= threshold)
    assert first_kept > stages[0]  # the tiny data has stages to skip
    skipping = dataclasses.replace(TINY, curriculum_min_stage_items=threshold)
    posterior = dataclasses.replace(TINY, validation_latent="posterior")
    config = tiny_generator_config(epochs=2, max_sub_epochs=1, curriculum_step=8)
    runs = {}
    for name, model_config in (("ours", TINY), ("skipping", skipping), ("posterior", posterior)):
        run = fresh_folder(trained_autoencoder, tmp_path / name)
        (run / "model_config.json").unlink()
        train_generator(small_data, run, model_config, config, text_features=fake_cache(model_config))
        runs[name] = read_csv_rows(run / "logs" / "generator_val.csv")
    assert int(runs["skipping"][0]["max_snippets"]) == first_kept
    assert int(runs["ours"][0]["max_snippets"]) == stages[0]
    # The same training, validated on the posterior's z instead of the prior's: same training
    # loss, another validation loss.
    assert runs["posterior"][0]["train_loss"] == runs["ours"][0]["train_loss"]
    assert float(runs["posterior"][0]["val_loss"]) != float(runs["ours"][0]["val_loss"])


def test_generator_and_decoder_stages_train_with_a_mirrored_posterior(small_data: Path, trained_autoencoder: Path,
                                                                      tmp_path: Path) -> None:
    # The side and the travel views together, as `--posterior-mirror 0.5 --posterior-travel-scale 2`.
    mirrored = dataclasses.replace(TINY, posterior_mirror_ratio=0.5, posterior_travel_scale=2.0)
    run = fresh_folder(trained_autoencoder, tmp_path / "run")
    (run / "model_config.json").unlink()
    result = train_generator(small_data, run, mirrored, tiny_generator_config(epochs=1),
                             text_features=fake_cache(mirrored))
    assert result.steps > 0 and np.isfinite(result.metrics["val_loss"])
    saved = ModelConfig.load(run / "model_config.json")
    assert (saved.posterior_mirror_ratio, saved.posterior_travel_scale) == (0.5, 2.0)
    refined = train_decoder(small_data, run, mirrored, train_preset("decoder", "tiny"),
                            text_features=fake_cache(mirrored))
    assert refined.steps == 6 and "val_generated_total" in refined.metrics


def test_every_stage_trains_with_the_root_path_loss_and_the_feedback_gradient(small_data: Path,
                                                                             tmp_path: Path) -> None:
    # As `--lambda-root-path 0.25 --feedback-gradient --lambda-amplitude 0.5`, given to every stage.
    config = dataclasses.replace(TINY, lambda_root_path=0.25, feedback_gradient=True, lambda_amplitude=0.5)
    run = tmp_path / "run"
    train_autoencoder(small_data, run, config, train_preset("autoencoder", "tiny"))
    ae_rows = read_csv_rows(run / "logs" / "autoencoder_train.csv")
    assert float(ae_rows[-1]["ae_root_path"]) > 0
    # The logged total is the weighted sum, the root path term included.
    last = {k: float(v) for k, v in ae_rows[-1].items() if k.startswith("ae_")}
    assert last["ae_total"] == pytest.approx(last["ae_reconstruction"] + 0.001 * last["ae_sparsity"]
                                             + 0.001 * last["ae_smoothness"] + 0.25 * last["ae_root_path"], rel=1e-4)
    result = train_generator(small_data, run, config, tiny_generator_config(epochs=1),
                             text_features=fake_cache(config))
    assert result.steps > 0 and np.isfinite(result.metrics["val_loss"])
    assert result.metrics["train_loss_root_path"] > 0 and result.metrics["train_loss_amplitude"] > 0
    saved = ModelConfig.load(run / "model_config.json")
    assert (saved.lambda_root_path, saved.feedback_gradient) == (0.25, True)
    refined = train_decoder(small_data, run, config, train_preset("decoder", "tiny"), text_features=fake_cache(config))
    assert refined.steps == 6 and np.isfinite(refined.metrics["val_loss"])
    assert refined.metrics["val_real_root_path"] > 0


def test_decoder_stage_can_add_the_root_path_term_to_a_model_trained_without_it(small_data: Path,
                                                                               trained_autoencoder: Path,
                                                                               tmp_path: Path) -> None:
    run = fresh_folder(trained_autoencoder, tmp_path / "run")
    train_generator(small_data, run, TINY, tiny_generator_config(epochs=1), text_features=fake_cache(TINY))
    stage = dataclasses.replace(train_preset("decoder", "tiny"), generated_weight=0.0, lambda_velocity=0.0)
    torch.manual_seed(0)
    plain = train_decoder(small_data, run, TINY, stage, text_features=fake_cache(TINY), resume=False)
    torch.manual_seed(0)
    weighted = train_decoder(small_data, run, TINY, dataclasses.replace(stage, lambda_root_path=2.0),
                             text_features=fake_cache(TINY), resume=False)
    # Same model config; only this stage's loss adds the term (logged either way).
    assert plain.metrics["train_loss"] == pytest.approx(plain.metrics["train_real_reconstruction"], rel=1e-5)
    assert weighted.metrics["train_loss"] > weighted.metrics["train_real_reconstruction"]
    with pytest.raises(InputError, match="lambda_root_path"):
        dataclasses.replace(stage, lambda_root_path=-1.0)


def test_the_autoencoder_can_add_its_own_root_path_term_late(small_data: Path, tmp_path: Path) -> None:
    # As `--ae-root-path 1 --ae-root-path-from-step 12` over 20 tiny steps, on a model config without the term.
    stage = dataclasses.replace(train_preset("autoencoder", "tiny"), log_every=1, lambda_root_path=1.0,
                                root_path_from_step=12, root_path_lr=1e-4)
    run = tmp_path / "run"
    train_autoencoder(small_data, run, TINY, stage)
    # The late phase runs at its own learning rate.
    logged_lr = [float(row["lr"]) for row in read_csv_rows(run / "logs" / "autoencoder_train.csv")]
    assert logged_lr == [stage.lr] * 12 + [1e-4] * 8
    rows = [{k: float(v) for k, v in row.items() if k.startswith("ae_")}
            for row in read_csv_rows(run / "logs" / "autoencoder_train.csv")]
    assert len(rows) == 20
    plain = rows[:12]
    weighted = rows[12:]
    for row in plain:  # the term is logged but not yet in the total
        assert row["ae_root_path"] > 0
        assert row["ae_total"] == pytest.approx(row["ae_reconstruction"] + 0.001 * row["ae_sparsity"]
                                                + 0.001 * row["ae_smoothness"], rel=1e-4)
    for row in weighted:
        assert row["ae_total"] == pytest.approx(row["ae_reconstruction"] + 0.001 * row["ae_sparsity"]
                                                + 0.001 * row["ae_smoothness"] + row["ae_root_path"], rel=1e-4)
    # Validation weighs the term as the end of the run does.
    val = read_csv_rows(run / "logs" / "autoencoder_val.csv")[-1]
    assert float(val["val_ae_total"]) > float(val["val_ae_reconstruction"]) + float(val["val_ae_root_path"]) * 0.99
    # A schedule resumed mid-run is the same as one run through (the weight is a function of the step).
    stopped = tmp_path / "stopped"
    train_autoencoder(small_data, stopped, TINY, dataclasses.replace(stage, max_steps=15))
    train_autoencoder(small_data, stopped, TINY, stage)
    a, b = load_weights(run / "autoencoder.safetensors"), load_weights(stopped / "autoencoder.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)
    # The model config is untouched, and the folder records the stage's own weight.
    assert ModelConfig.load(run / "model_config.json").lambda_root_path == 0.0
    recorded = json.loads((run / "train_autoencoder.json").read_text())["train_config"]
    assert (recorded["lambda_root_path"], recorded["root_path_from_step"]) == (1.0, 12)
    assert stage.root_path_weight(0.25, 11) == 0.0 and stage.root_path_weight(0.25, 12) == 1.0
    for bad, match in ((dict(root_path_from_step=-1), "root_path_from_step must be >= 0"),
                       (dict(root_path_from_step=20), "must be below max_steps"),
                       (dict(lambda_root_path=-0.5), "lambda_root_path must be >= 0"),
                       (dict(root_path_lr=0.0), "root_path_lr must be > 0")):
        with pytest.raises(InputError, match=match):
            dataclasses.replace(stage, **bad)


def test_root_path_and_feedback_options_reach_the_config_and_the_recorded_command(small_data: Path, tmp_path: Path,
                                                                                 capsys) -> None:
    run = tmp_path / "m"
    options = ["--lambda-root-path", "0.25", "--feedback-gradient", "--teacher-forcing", "0.8",
               "--lambda-amplitude", "0.5", "--amplitude-without-root-velocity", "--amplitude-root-weight", "16",
               "--curriculum-patience", "16"]
    assert run_cli(["train", "autoencoder", "--data", str(small_data), "--preset", "tiny", "--out", str(run),
                    "--max-steps", "2", *options], capsys)[0] == 0
    saved = ModelConfig.load(run / "model_config.json")
    assert (saved.lambda_root_path, saved.feedback_gradient, saved.teacher_forcing_ratio) == (0.25, True, 0.8)
    command = json.loads((run / "train_autoencoder.json").read_text())["command"]
    assert "--lambda-root-path 0.25" in command and "--feedback-gradient" in command
    assert "--teacher-forcing 0.8" in command and "--lambda-amplitude 0.5" in command
    assert saved.lambda_amplitude == 0.5 and saved.amplitude_root_velocity is False
    assert saved.amplitude_root_weight == 16.0
    assert "--amplitude-without-root-velocity" in command and "--amplitude-root-weight 16.0" in command
    assert saved.curriculum_patience == 16 and "--curriculum-patience 16" in command
    # The patience is the curriculum's early stop: at least a stage's cap, every stage runs it all.
    curriculum = curriculum_config(saved, GeneratorTrainConfig(final_stage_sub_epochs=16))
    assert curriculum.patience == 16
    last = len(curriculum.stages) - 1
    cap = curriculum.sub_epoch_cap(last)
    assert cap > 3  # the default patience would have ended the stage after 3 sub-epochs without a minimum
    state = CurriculumState(stage_index=last)
    for k in range(cap - 1):  # never a new minimum after the first
        state = state.after_validation(curriculum, 0.4 + 0.001 * min(k, 1))
    assert not state.finished and state.sub_epochs == cap - 1
    assert state.after_validation(curriculum, 0.401).finished
    code, _, err = run_cli(["train", "autoencoder", "--data", str(small_data), "--preset", "tiny",
                            "--out", str(tmp_path / "n"), "--no-curriculum", "--curriculum-patience", "4"], capsys)
    assert_one_line_error(code, err, "--curriculum-patience needs the curriculum")
    # Every stage of a folder shares one config: a generator run without the options is refused.
    code, _, err = run_cli(["train", "generator", "--data", str(small_data), "--preset", "tiny", "--out", str(run),
                            "--max-steps", "1"], capsys)
    assert_one_line_error(code, err, "lambda_root_path")
    code, _, err = run_cli(["train", "evaluator", "--data", str(small_data), "--preset", "tiny",
                            "--out", str(tmp_path / "e"), "--feedback-gradient"], capsys)
    assert_one_line_error(code, err, "only apply to the model stages")
    code, _, err = run_cli(["train", "evaluator", "--data", str(small_data), "--preset", "tiny",
                            "--out", str(tmp_path / "e"), "--curriculum-patience", "4"], capsys)
    assert_one_line_error(code, err, "--curriculum-patience only apply to the model stages")


def test_the_generator_stage_may_set_its_recipe_on_a_folder_holding_only_the_autoencoder(small_data: Path,
                                                                                        tmp_path: Path,
                                                                                        capsys) -> None:
    # The README's recipe: the autoencoder without the generator's options, then the generator with them.
    run = tmp_path / "m"
    stage = ["--data", str(small_data), "--preset", "tiny", "--out", str(run), "--max-steps", "1"]
    assert run_cli(["train", "autoencoder", *stage], capsys)[0] == 0
    # What the autoencoder read cannot change under it.
    code, _, err = run_cli(["train", "generator", *stage, "--lambda-root-path", "0.5"], capsys)
    assert_one_line_error(code, err, "lambda_root_path: 0.0 -> 0.5")
    recipe = ["--posterior-mirror", "0.5", "--posterior-travel-scale", "2"]
    # A generator run that left only its resume state has trained with the folder's recipe.
    state = run / "state" / "generator_latest.pt"
    state.write_bytes(b"")
    code, _, err = run_cli(["train", "generator", *stage, *recipe], capsys)
    assert_one_line_error(code, err, "posterior_mirror_ratio: 0.0 -> 0.5")
    state.unlink()
    assert run_cli(["train", "generator", *stage, *recipe], capsys)[0] == 0
    saved = ModelConfig.load(run / "model_config.json")
    assert (saved.posterior_mirror_ratio, saved.posterior_travel_scale) == (0.5, 2.0)
    # Once a generator is trained, every later stage (and the generator again) must match it.
    code, _, err = run_cli(["train", "generator", *stage, "--posterior-mirror", "0.2", "--posterior-travel-scale",
                            "2"], capsys)
    assert_one_line_error(code, err, "posterior_mirror_ratio: 0.5 -> 0.2")
    code, _, err = run_cli(["train", "decoder", *stage], capsys)
    assert_one_line_error(code, err, "another config")


def test_an_autoencoder_with_its_own_root_path_weight_leaves_the_generator_free_to_choose_one(
        small_data: Path, tmp_path: Path, capsys) -> None:
    run = tmp_path / "m"
    stage = ["--data", str(small_data), "--preset", "tiny", "--out", str(run)]
    assert run_cli(["train", "autoencoder", *stage, "--max-steps", "3", "--ae-root-path", "1",
                    "--ae-root-path-from-step", "2"], capsys)[0] == 0
    command = json.loads((run / "train_autoencoder.json").read_text())["command"]
    assert "--ae-root-path 1.0 --ae-root-path-from-step 2" in command
    # The autoencoder never read the model's lambda_root_path, so the generator may set it.
    assert run_cli(["train", "generator", *stage, "--max-steps", "1", "--lambda-root-path", "0.25"], capsys)[0] == 0
    assert ModelConfig.load(run / "model_config.json").lambda_root_path == 0.25
    code, _, err = run_cli(["train", "generator", *stage, "--max-steps", "1", "--ae-root-path", "1"], capsys)
    assert_one_line_error(code, err, "--ae-root-path only applies to the autoencoder stage")


def test_fine_tuning_starts_from_the_model_its_autoencoder_and_the_full_length_stage(
        small_data: Path, trained_generator: Path, tmp_path: Path) -> None:
    from seqmotion.errors import CheckpointError

    source = fresh_folder(trained_generator, tmp_path / "source")
    run = tmp_path / "fine_tuned"
    # A step too small to move: the weights saved are the ones training started from.
    train = tiny_generator_config(epochs=None, max_steps=1, lr=1e-9, init_from=str(source))
    result = train_generator(small_data, run, TINY, train, text_features=fake_cache(TINY))
    # The generator's codes belong to its autoencoder and normaliser: both are taken over.
    for name in ("autoencoder.safetensors", "normalizer.safetensors"):
        assert (run / name).read_bytes() == (source / name).read_bytes()
    stages = result.extra["curriculum_state"]
    assert stages["stage_index"] == len(curriculum_config(TINY, train).stages) - 1
    # The source's weights, not a fresh start's.
    started = load_weights(source / "generator.safetensors")
    tuned = load_weights(run / "generator.safetensors")
    torch.manual_seed(train.seed)
    fresh = SequentialMotionGenerator(TINY, fake_cache(TINY)).state_dict()
    names = [k for k in started if k.startswith("vae.") and started[k].is_floating_point()]
    moved = sum(float((tuned[k] - started[k]).norm()) for k in names)
    apart = sum(float((fresh[k] - started[k]).norm()) for k in names)
    assert moved < 1e-3 * apart

    # Another autoencoder in the folder is refused, not mixed with the source's generator.
    other = fresh_folder(trained_generator, tmp_path / "other")
    (other / "autoencoder.safetensors").write_bytes((source / "generator.safetensors").read_bytes())
    with pytest.raises(CheckpointError, match="differs from"):
        train_generator(small_data, other, TINY, train, text_features=fake_cache(TINY))
    (source / "generator.safetensors").unlink()
    with pytest.raises(CheckpointError, match=r"generator\.safetensors missing"):
        train_generator(small_data, tmp_path / "third", TINY, train, text_features=fake_cache(TINY))
    assert not (tmp_path / "third").exists()  # a refused run leaves nothing behind


def test_fine_tuning_onto_a_new_corpus_carries_the_autoencoder_then_the_generator_over(
        small_data: Path, trained_generator: Path, tmp_path: Path) -> None:
    from seqmotion.errors import CheckpointError

    source = fresh_folder(trained_generator, tmp_path / "source")
    new_corpus = make_sequential_dataset(tmp_path / "new_corpus", num_sequences=20, seed=3)
    run = tmp_path / "fine_tuned"
    ae_config = dataclasses.replace(train_preset("autoencoder", "tiny"), max_steps=2, init_from=str(source))
    train_autoencoder(new_corpus, run, TINY, ae_config)
    # The codes keep their meaning only under the source's normaliser, not the new corpus's.
    assert (run / "normalizer.safetensors").read_bytes() == (source / "normalizer.safetensors").read_bytes()
    # It starts from the autoencoder the source generates with: its generator's copy.
    started = {k.removeprefix("autoencoder."): v for k, v in load_weights(source / "generator.safetensors").items()
               if k.startswith("autoencoder.")}
    tuned_ae = load_weights(run / "autoencoder.safetensors")
    assert started.keys() == tuned_ae.keys()
    fresh_ae = MotionAutoencoder(TINY).state_dict()
    moved = sum(float((tuned_ae[k] - started[k]).norm()) for k in started)
    apart = sum(float((fresh_ae[k] - started[k]).norm()) for k in started)
    assert 0 < moved < 0.1 * apart  # a few steps from the source's weights, far from a fresh start

    # The generator then starts from the source's generator but keeps the folder's autoencoder.
    train = tiny_generator_config(epochs=None, max_steps=1, lr=1e-9, init_from=str(source))
    train_generator(new_corpus, run, TINY, train, text_features=fake_cache(TINY))
    generator = load_weights(run / "generator.safetensors")
    for name, value in tuned_ae.items():
        assert torch.allclose(generator[f"autoencoder.{name}"], value, atol=1e-6), name
    source_generator = load_weights(source / "generator.safetensors")
    vae = [k for k in source_generator if k.startswith("vae.") and source_generator[k].is_floating_point()]
    assert all(torch.allclose(generator[k], source_generator[k], atol=1e-5) for k in vae)

    # A fine-tune that has not finished (killed: its record has no result) is refused.
    record_path = run / "train_autoencoder.json"
    record = json.loads(record_path.read_text())
    unfinished = {k: v for k, v in record.items() if k not in ("steps", "stop_reason", "final_metrics")}
    record_path.write_text(json.dumps(unfinished))
    with pytest.raises(CheckpointError, match="has not finished"):
        train_generator(new_corpus, run, TINY, train, text_features=fake_cache(TINY))
    record_path.write_text(json.dumps(record))

    # An autoencoder fine-tuned from another model is still refused.
    other_source = fresh_folder(trained_generator, tmp_path / "other_source")
    with pytest.raises(CheckpointError, match="differs from"):
        train_generator(new_corpus, run, TINY, dataclasses.replace(train, init_from=str(other_source)),
                        text_features=fake_cache(TINY))
    # And an autoencoder fine-tune refuses a folder holding another normaliser.
    plain = tmp_path / "plain"
    train_autoencoder(new_corpus, plain, TINY, dataclasses.replace(ae_config, init_from=None))
    with pytest.raises(CheckpointError, match="differs from"):
        train_autoencoder(new_corpus, plain, TINY, ae_config)


def test_resuming_on_other_data_is_refused(small_data: Path, tmp_path: Path) -> None:
    from seqmotion.errors import CheckpointError

    config = dataclasses.replace(train_preset("autoencoder", "tiny"), max_steps=3, checkpoint_every=100)
    run = tmp_path / "run"
    train_autoencoder(small_data, run, TINY, config)
    other = make_sequential_dataset(tmp_path / "other", num_sequences=20, seed=3)
    # The normaliser of the first data stays in the folder; the resume itself must refuse.
    with pytest.raises(CheckpointError, match=r"was trained on other data .*train_windows"):
        train_autoencoder(other, run, TINY, dataclasses.replace(config, max_steps=6))
    assert train_autoencoder(small_data, run, TINY, dataclasses.replace(config, max_steps=6)).steps == 6
