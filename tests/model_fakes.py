"""Tiny stand-ins for the frozen text encoders, shared by the model tests.

They give each text a fixed pseudo-random feature (seeded by a hash of the text), so tests are
deterministic and fast, and they count how many texts they were asked to encode.
"""

from __future__ import annotations

import dataclasses
import hashlib

import torch

from seqmotion.model import FrozenTextFeatureCache, ModelConfig, SegmentBatch, SequentialMotionGenerator


def _text_generator(text: str, salt: str) -> torch.Generator:
    seed = int(hashlib.sha256(f"{salt}:{text}".encode()).hexdigest()[:12], 16)
    return torch.Generator().manual_seed(seed)


class FakeSentenceEncoder:
    def __init__(self, dim: int, identifier: str = "fake-sentence") -> None:
        self.dim = dim
        self.identifier = identifier
        self.encoded: list[str] = []

    def encode_sentences(self, texts: list[str]) -> torch.Tensor:
        self.encoded.extend(texts)
        rows = [torch.randn(self.dim, generator=_text_generator(t, "s")) for t in texts]
        return torch.nn.functional.normalize(torch.stack(rows), dim=-1)


class FakeTokenEncoder:
    """One feature row per whitespace word plus two (the [CLS] / [SEP] stand-ins)."""

    def __init__(self, dim: int, identifier: str = "fake-tokens") -> None:
        self.dim = dim
        self.identifier = identifier
        self.encoded: list[str] = []

    def encode_tokens(self, texts: list[str]) -> list[torch.Tensor]:
        self.encoded.extend(texts)
        return [torch.randn(len(t.split()) + 2, self.dim, generator=_text_generator(t, "t")) for t in texts]


def fake_cache(config: ModelConfig) -> FrozenTextFeatureCache:
    return FrozenTextFeatureCache(
        FakeSentenceEncoder(config.sentence_feature_dim), FakeTokenEncoder(config.token_feature_dim + config.pos_dim)
    )


def tiny_model(seed: int = 0, mode: str = "st2m", **changes) -> SequentialMotionGenerator:
    """A tiny-preset generator with fake text features; ``changes`` are ModelConfig fields."""
    config = dataclasses.replace(ModelConfig.preset("tiny", mode=mode), **changes)
    torch.manual_seed(seed)
    return SequentialMotionGenerator(config, fake_cache(config))


TEXTS_A = ("a person walks forward", "someone jumps", "a man waves with the left hand")
TEXTS_B = ("then sits down on a chair", "he turns around", "and does it again with the other hand")


def random_pair(seed: int = 0, frames_a: int = 24, frames_b: int = 20,
                lengths_a: tuple[int, ...] = (24, 16, 8), lengths_b: tuple[int, ...] = (20, 12, 4),
                ) -> tuple[SegmentBatch, SegmentBatch]:
    """A batch of three pairs of random normalised motions, zero past their lengths."""
    g = torch.Generator().manual_seed(seed)

    def segment(texts, frames, lengths):
        motion = torch.randn(len(texts), frames, 263, generator=g)
        valid = torch.arange(frames).unsqueeze(0) < torch.tensor(lengths).unsqueeze(1)
        return SegmentBatch(texts, motion * valid.unsqueeze(-1), torch.tensor(lengths))

    return segment(TEXTS_A, frames_a, lengths_a), segment(TEXTS_B, frames_b, lengths_b)
