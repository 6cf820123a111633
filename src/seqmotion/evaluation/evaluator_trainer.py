"""The text-motion matching evaluator, trained contrastively on concatenated adjacent pairs.

The paper evaluates with T2M's ``text_mot_match`` networks retrained on its own data, where a
test item is an adjacent pair of segments: the motion is A followed by B (up to 2 × 196 frames)
and the text is A's tokens followed by B's. This stage trains
such an evaluator on the ``train`` split of any sequential dataset (the built-in corpus,
BABEL-TEACH, STDM), validating on ``val``.

The loss is T2M's (Hadsell et al.): for matching (text, motion) pairs d², for mismatched ones
max(0, margin - d)², with margin 10 and the mismatches made by rolling the motion embeddings
of the batch by a random shift. Two deliberate departures from the official trainer:

* T2M draws the shift from ``[0, batch - 2]``, so a shift of 0 now and then labels every
  matching pair of a batch as a mismatch. We draw from ``[1, batch - 1]``;
  ``reproduce_zero_shift=True`` restores the official draw.
* T2M freezes a movement encoder pre-trained as an autoencoder and trains only the two GRU
  encoders; ours trains the movement encoder jointly (one stage instead of two, and the
  evaluator stays independent of the generator's autoencoder). An official checkpoint still
  loads unchanged, since the module layout is the same.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import Dataset

from seqmotion.data.folders import SplitData, check_split, detect_data_format, load_split, training_normalizer
from seqmotion.data.sequential import corpus_identity
from seqmotion.errors import DataFormatError, InputError
from seqmotion.evaluation.evaluator import EvaluatorConfig, TextMotionEvaluator, save_evaluator
from seqmotion.evaluation.word_features import WordFeatures, pair_tagged_text
from seqmotion.fileio import check_output_location
from seqmotion.representation import Normalizer
from seqmotion.training.config import EvaluatorTrainConfig
from seqmotion.training.datasets import MotionStore
from seqmotion.training.distributed import Runtime, single_process_runtime
from seqmotion.training.loop import EpochStage, run_epoch_stage
from seqmotion.training.run_folder import StageResult

log = logging.getLogger(__name__)

STAGE = "evaluator"


@dataclasses.dataclass(frozen=True)
class PairItem:
    """One adjacent pair as the evaluator reads it: the joined tagged text and normalised motion."""

    text: str
    motion: torch.Tensor  # (frames, 263), frames a multiple of 4


@dataclasses.dataclass(frozen=True)
class PairTextBatch:
    """A collated batch: word features of the joined texts and the zero-padded joined motions."""

    word_embs: torch.Tensor  # (B, L, word_dim)
    pos_onehot: torch.Tensor  # (B, L, pos_dim)
    text_lengths: torch.Tensor  # (B,)
    motions: torch.Tensor  # (B, T, 263)
    motion_lengths: torch.Tensor  # (B,) frames

    def __len__(self) -> int:
        return int(self.motions.shape[0])


class PairDataset(Dataset):
    """Adjacent pairs of a split, normalised once into a shared read-only store."""

    def __init__(self, split: SplitData, normalizer: Normalizer, unit_length: int = 4, max_frames: int = 196) -> None:
        self.pairs = split.cropped_pairs(unit_length, max_frames)
        if not self.pairs:
            raise DataFormatError(f"split {split.split!r} of {split.root} has no adjacent pair of segments")
        self.store = MotionStore.build(split.motions, normalizer)
        self.texts = [pair_tagged_text(split.captions[a][0].tagged, split.captions[b][0].tagged)
                      for a, b, _, _ in self.pairs]

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, index: int) -> PairItem:
        a, b, crop_a, crop_b = self.pairs[index]
        frames = np.concatenate([self.store.frames(a, crop_a.start, crop_a.stop),
                                 self.store.frames(b, crop_b.start, crop_b.stop)])
        return PairItem(self.texts[index], torch.from_numpy(frames))


class PairCollator:
    """Pads a list of :class:`PairItem` into a :class:`PairTextBatch`, word features from a per-text cache."""

    def __init__(self, word_features: WordFeatures, max_words: int) -> None:
        self.word_features = word_features
        self.max_words = max_words
        self._cache: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}

    def precompute(self, texts: Sequence[str], chunk: int = 512) -> None:
        """Encode every distinct text once (the word features are frozen)."""
        todo = sorted(set(texts) - set(self._cache))
        for start in range(0, len(todo), chunk):
            part = todo[start : start + chunk]
            words, pos, lengths = self.word_features.encode(part, self.max_words)
            for i, text in enumerate(part):
                n = int(lengths[i])
                self._cache[text] = (words[i, :n].clone(), pos[i, :n].clone())

    def __call__(self, items: Sequence[PairItem]) -> PairTextBatch:
        self.precompute([item.text for item in items])
        texts = [self._cache[item.text] for item in items]
        text_lengths = torch.tensor([w.shape[0] for w, _ in texts], dtype=torch.int64)
        motion_lengths = torch.tensor([item.motion.shape[0] for item in items], dtype=torch.int64)
        return PairTextBatch(
            word_embs=nn.utils.rnn.pad_sequence([w for w, _ in texts], batch_first=True),
            pos_onehot=nn.utils.rnn.pad_sequence([p for _, p in texts], batch_first=True),
            text_lengths=text_lengths,
            motions=nn.utils.rnn.pad_sequence([item.motion for item in items], batch_first=True),
            motion_lengths=motion_lengths,
        )


def contrastive_loss(distance: torch.Tensor, mismatched: bool, margin: float) -> torch.Tensor:
    """Hadsell et al.'s loss on distances of matching (d²) or mismatched (max(0, m - d)²) pairs."""
    if mismatched:
        return torch.clamp(margin - distance, min=0).pow(2).mean()
    return distance.pow(2).mean()


def mismatch_shift(batch_size: int, generator: torch.Generator, reproduce_zero_shift: bool) -> int:
    """How far to roll the motions of a batch so that text i meets another pair's motion."""
    if batch_size < 2:
        raise InputError("contrastive training needs batches of at least 2 pairs")
    if reproduce_zero_shift:
        # T2M's draw, np.random.randint(0, batch - 1): 0 is possible and then every
        # "mismatch" is the matching pair itself.
        return int(torch.randint(0, batch_size - 1, (1,), generator=generator))
    return int(torch.randint(1, batch_size, (1,), generator=generator))


def in_batch_top1(text_embeddings: torch.Tensor, motion_embeddings: torch.Tensor) -> float:
    """Fraction of texts whose nearest motion in the batch is their own (a quick validation signal)."""
    distances = torch.cdist(text_embeddings, motion_embeddings)
    own = torch.arange(len(distances), device=distances.device)
    return float((distances.argmin(dim=1) == own).float().mean())


def train_evaluator(data_root: str | os.PathLike[str], out_dir: str | os.PathLike[str],
                    evaluator_config: EvaluatorConfig, train_config: EvaluatorTrainConfig,
                    word_features: WordFeatures, *, runtime: Runtime | None = None, resume: bool = True,
                    tensorboard: bool = False, command: Sequence[str] | None = None) -> StageResult:
    """Train (or resume training) an evaluator on ``data_root``'s adjacent pairs into ``out_dir``."""
    started = time.perf_counter()
    runtime = runtime or single_process_runtime(train_config.device)
    if runtime.distributed:
        raise InputError("the evaluator trains in one process; run it without torchrun")
    out = check_output_location(out_dir, "folder")  # before any data is read
    data_format = detect_data_format(data_root)
    for split in ("train", "val"):
        check_split(data_root, split)
    normalizer = training_normalizer(data_root)
    unit = evaluator_config.unit_length
    train_set = PairDataset(load_split(data_root, "train", data_format), normalizer, unit)
    val_set = PairDataset(load_split(data_root, "val", data_format), normalizer, unit)
    if len(train_set) < train_config.batch_size:
        raise DataFormatError(
            f"{data_root} has {len(train_set)} training pairs, fewer than one batch of {train_config.batch_size}"
        )
    collate = PairCollator(word_features, evaluator_config.max_words)
    collate.precompute(train_set.texts + val_set.texts)
    data_info = {"root": str(Path(data_root).resolve()), "format": data_format,
                 "train_pairs": len(train_set), "val_pairs": len(val_set),
                 "corpus": corpus_identity(data_root)}
    metadata = {"data": data_info, "train_config": train_config.to_dict(),
                "command": list(command) if command else None}

    torch.manual_seed(train_config.seed)
    model = TextMotionEvaluator(evaluator_config).to(runtime.device)
    optimizer = torch.optim.Adam(model.parameters(), lr=train_config.lr)
    device = runtime.device
    shifts = torch.Generator().manual_seed(train_config.seed + 1)

    def embeddings(network: nn.Module, batch: PairTextBatch) -> tuple[torch.Tensor, torch.Tensor]:
        text = network.embed_texts(batch.word_embs.to(device), batch.pos_onehot.to(device), batch.text_lengths)
        motion = network.embed_motions(batch.motions.to(device), batch.motion_lengths)
        return text, motion

    def train_step(network: nn.Module, batch: PairTextBatch) -> tuple[torch.Tensor, dict[str, float]]:
        text, motion = embeddings(network, batch)
        shift = mismatch_shift(len(batch), shifts, train_config.reproduce_zero_shift)
        matched = contrastive_loss(nn.functional.pairwise_distance(text, motion), False, train_config.margin)
        mismatched = contrastive_loss(nn.functional.pairwise_distance(text, motion.roll(shift, dims=0)), True,
                                      train_config.margin)
        loss = matched + mismatched
        return loss, {"loss": float(loss.detach()), "matched": float(matched.detach()),
                      "mismatched": float(mismatched.detach()), "top1": in_batch_top1(text.detach(), motion.detach())}

    def eval_step(network: nn.Module, batch: PairTextBatch) -> dict[str, float]:
        text, motion = embeddings(network, batch)
        # A fixed shift of 1 keeps validation losses comparable between epochs.
        matched = contrastive_loss(nn.functional.pairwise_distance(text, motion), False, train_config.margin)
        mismatched = contrastive_loss(nn.functional.pairwise_distance(text, motion.roll(1, dims=0)), True,
                                      train_config.margin)
        return {"loss": float(matched + mismatched), "top1": in_batch_top1(text, motion)}

    def save() -> None:
        save_evaluator(model, out, normalizer, word_features.identifier, metadata)

    out.mkdir(parents=True, exist_ok=True)
    spec = EpochStage(stage=STAGE, model=model, optimizer=optimizer, train_step=train_step, eval_step=eval_step,
                      save_weights=save, train_set=train_set, val_set=val_set, collate=collate, weights=out,
                      data_info=data_info)
    return run_epoch_stage(spec, train_config, runtime, out, resume=resume, tensorboard=tensorboard, command=command,
                           started=started)
