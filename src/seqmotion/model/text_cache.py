"""Frozen text features computed once per unique text, in memory and optionally on disk.

Frozen features depend only on the text, so :class:`FrozenTextFeatureCache` computes them once
(persisted as safetensors, keyed by a digest of the text and the encoder's identity) instead of
at every training step; :func:`build_text_feature_cache` builds the one a model config names.
"""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Sequence
from pathlib import Path

import torch

from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import atomic_path
from seqmotion.model.config import ModelConfig
from seqmotion.model.text_encoders import (
    CLIP_DEFAULT_SOURCE,
    ClipTextEncoder,
    GloveTokenEncoder,
    MiniLMEncoder,
    SentenceEncoder,
    TokenEncoder,
)

log = logging.getLogger(__name__)


_CACHE_FORMAT = "1"


class FrozenTextFeatureCache:
    """Frozen sentence / token features, computed once per unique text and kept.

    Missing texts are encoded in one batched call; results are kept in memory and, when ``path``
    is given, in a safetensors file (loaded at construction, written by :meth:`save`). The file
    records which encoders made it, and a cache made by other encoders is refused.
    """

    def __init__(self, sentence_encoder: SentenceEncoder | None, token_encoder: TokenEncoder | None,
                 path: str | os.PathLike[str] | None = None) -> None:
        self.sentence_encoder = sentence_encoder
        self.token_encoder = token_encoder
        self.path = None if path is None else Path(path)
        self._sentences: dict[str, torch.Tensor] = {}
        self._tokens: dict[str, torch.Tensor] = {}
        self._disk: dict[str, torch.Tensor] = {}  # digest-keyed entries read from ``path``
        self._disk_metadata: dict[str, str] = {}
        self._dirty = False
        if self.path is not None and self.path.exists():
            self._load()

    @property
    def sentence_dim(self) -> int:
        return 0 if self.sentence_encoder is None else self.sentence_encoder.dim

    @property
    def token_dim(self) -> int:
        return 0 if self.token_encoder is None else self.token_encoder.dim

    def __len__(self) -> int:
        """Number of texts whose features are held in memory (sentence and token entries counted apart)."""
        return len(self._sentences) + len(self._tokens)

    def sentence_features(self, texts: Sequence[str]) -> torch.Tensor:
        """(B, sentence_dim) CPU float32, one row per text (duplicates share the computation)."""
        if self.sentence_encoder is None:
            raise InputError("this text feature cache has no sentence encoder")
        texts = check_texts(texts)
        self._fill(self._sentences, "sentence.", texts, lambda new: list(self.sentence_encoder.encode_sentences(new)))
        return torch.stack([self._sentences[t] for t in texts])

    def token_features(self, texts: Sequence[str]) -> tuple[torch.Tensor, torch.Tensor]:
        """Zero-padded (B, L_max, token_dim) CPU float32 and the token counts (B,) int64."""
        if self.token_encoder is None:
            raise InputError("this text feature cache has no token encoder")
        texts = check_texts(texts)
        self._fill(self._tokens, "tokens.", texts, self.token_encoder.encode_tokens)
        rows = [self._tokens[t] for t in texts]
        lengths = torch.tensor([r.shape[0] for r in rows], dtype=torch.int64)
        padded = rows[0].new_zeros(len(rows), int(lengths.max()), rows[0].shape[1])
        for i, r in enumerate(rows):
            padded[i, : r.shape[0]] = r
        return padded, lengths

    def precompute(self, sentence_texts: Sequence[str] = (), token_texts: Sequence[str] = ()) -> None:
        """Encode a whole dataset's texts up front (then :meth:`save` to keep them on disk)."""
        if sentence_texts:
            self.sentence_features(sorted(set(sentence_texts)))
        if token_texts:
            self.token_features(sorted(set(token_texts)))

    def save(self) -> None:
        """Write every cached feature to ``path`` (atomically); a no-op when nothing is new."""
        if self.path is None or not self._dirty:
            return
        from safetensors.torch import save_file

        tensors = dict(self._disk)
        tensors.update({f"sentence.{_digest(t)}": v for t, v in self._sentences.items()})
        tensors.update({f"tokens.{_digest(t)}": v for t, v in self._tokens.items()})
        with atomic_path(self.path) as tmp:
            save_file({k: v.contiguous() for k, v in tensors.items()}, str(tmp), metadata=self._metadata())
        self._dirty = False
        log.info("saved %d frozen text features to %s", len(tensors), self.path)

    def _fill(self, store: dict[str, torch.Tensor], prefix: str, texts: list[str], encode) -> None:
        missing = [t for t in dict.fromkeys(texts) if t not in store]
        for text in missing:
            # Entries read from disk are keyed by digest; they move to the text-keyed store on use.
            value = self._disk.get(prefix + _digest(text))
            if value is not None:
                store[text] = value
        missing = [t for t in missing if t not in store]
        if not missing:
            return
        encoded = encode(missing)
        if len(encoded) != len(missing):
            raise RuntimeError(f"text encoder returned {len(encoded)} results for {len(missing)} texts")
        for text, value in zip(missing, encoded, strict=True):
            store[text] = value.detach().to("cpu", torch.float32).contiguous()
        self._dirty = True

    def _metadata(self) -> dict[str, str]:
        # For a role without an encoder here, keep the file's record: its entries are kept too.
        return {
            "cache_format": _CACHE_FORMAT,
            "sentence_encoder": self._disk_metadata.get("sentence_encoder", "") if self.sentence_encoder is None
            else self.sentence_encoder.identifier,
            "token_encoder": self._disk_metadata.get("token_encoder", "") if self.token_encoder is None
            else self.token_encoder.identifier,
        }

    def _load(self) -> None:
        from safetensors import SafetensorError, safe_open

        try:
            with safe_open(str(self.path), framework="pt") as handle:
                metadata = handle.metadata() or {}
                tensors = {key: handle.get_tensor(key) for key in handle.keys()}  # noqa: SIM118 - not iterable
        except (SafetensorError, OSError) as exc:
            raise DataFormatError(f"cannot read text feature cache {self.path}: {exc}") from exc
        if metadata.get("cache_format") != _CACHE_FORMAT:
            raise DataFormatError(f"{self.path} is not a seqmotion text feature cache (format {_CACHE_FORMAT})")
        for key, expected in self._metadata().items():
            # A role this cache has no encoder for is never read, so only compare the roles in use.
            if key != "cache_format" and expected and metadata.get(key, "") not in ("", expected):
                raise DataFormatError(
                    f"text feature cache {self.path} was made with {key} {metadata[key]!r}, not {expected!r}; "
                    "delete it to rebuild"
                )
        self._disk = tensors
        self._disk_metadata = metadata
        log.info("loaded %d frozen text features from %s", len(tensors), self.path)


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


def check_texts(texts: Sequence[str]) -> list[str]:
    """``texts`` as a list, refusing one bare string, an empty list and empty or non-string entries."""
    if isinstance(texts, str):
        raise InputError("expected a sequence of texts, got one string")
    texts = list(texts)
    if not texts:
        raise InputError("expected at least one text")
    for t in texts:
        if not isinstance(t, str) or not t.strip():
            raise InputError(f"every text must be a non-empty string, got {t!r}")
    return texts


def build_text_feature_cache(config: ModelConfig, *, device: str | torch.device = "cpu",
                             cache_path: str | os.PathLike[str] | None = None,
                             clip_source: str | os.PathLike[str] = CLIP_DEFAULT_SOURCE,
                             glove_dir: str | os.PathLike[str] | None = None) -> FrozenTextFeatureCache:
    """The frozen encoders that ``config`` names, behind one cache (MiniLM is loaded once if shared)."""
    minilm: MiniLMEncoder | None = None

    def get_minilm() -> MiniLMEncoder:
        nonlocal minilm
        if minilm is None:
            minilm = MiniLMEncoder(device=device, max_tokens=config.max_text_tokens)
        return minilm

    if config.global_text_encoder == "clip":
        sentence: SentenceEncoder = ClipTextEncoder(clip_source, device=device)
    else:
        sentence = get_minilm()
    if config.local_text_encoder == "glove":
        if glove_dir is None:
            raise InputError("local_text_encoder 'glove' needs glove_dir (the folder with T2M's our_vab_* files)")
        tokens: TokenEncoder = GloveTokenEncoder(glove_dir)
    else:
        tokens = get_minilm()
    return FrozenTextFeatureCache(sentence, tokens, cache_path)
