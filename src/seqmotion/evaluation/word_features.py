"""Word vectors and POS one-hots that the evaluator's text encoder reads.

Each text becomes ``sos`` + up to ``max_words`` tokens + ``eos``; every token gets a word vector
and T2M's 15-d part-of-speech one-hot. Two sources of word vectors:

* :class:`GloveWordFeatures`: T2M's own GloVe files (``our_vab_*``), which the official evaluators
  were trained on; needed to load those evaluators.
* :class:`MiniLMWordFeatures`: the offline default when the GloVe files are absent. Static 300-d
  vectors derived from the bundled MiniLM's input word-piece embeddings (no context, like GloVe),
  for evaluators we train ourselves.

Batches are zero-padded after each text's ``eos`` (T2M pads with the ``unk/OTHER`` row instead);
the text encoder packs by length, so padding is never read.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, Protocol

import torch
from torch import nn

from seqmotion.errors import CheckpointError, InputError
from seqmotion.model.text_cache import check_texts
from seqmotion.model.text_encoders import (
    GLOVE_VECTOR_DIM,
    POS_CATEGORIES,
    VIP_GROUP_OF_WORD,
    GloveTokenEncoder,
    MiniLMEncoder,
    parse_tagged_tokens,
)

WORD_DIM = GLOVE_VECTOR_DIM
POS_DIM = len(POS_CATEGORIES)
_POS_INDEX = {tag: i for i, tag in enumerate(POS_CATEGORIES)}
_OTHER = _POS_INDEX["OTHER"]

# Mean norm the MiniLM-derived vectors are scaled to: the order of GloVe 300-d vectors (a few
# units), so input_emb / pos_emb start in a similar regime either way. The exact value matters
# little: input_emb is learned.
MINILM_TARGET_MEAN_NORM = 5.0


class WordFeatures(Protocol):
    """Tagged texts -> padded word vectors, POS one-hots and token counts."""

    identifier: str
    word_dim: int

    def encode(self, tagged_texts: Sequence[str], max_words: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(B, L, word_dim) float32, (B, L, 15) float32, (B,) int64; counts include sos and eos."""
        ...


def pos_index(word: str, tag: str) -> int:
    """T2M's POS rule for a word in the vocabulary: the VIP group wins over the tagger's POS."""
    return _POS_INDEX.get(VIP_GROUP_OF_WORD.get(word, tag), _OTHER)


def pair_tagged_text(first_tagged: str, second_tagged: str, max_words_each: int = 20,
                     crop: Literal["each", "joined"] = "each") -> str:
    """The evaluator text for two adjacent segments: first's tokens then second's, cropped.

    ``crop="each"`` keeps at most ``max_words_each`` tokens of each text, so a long first text
    cannot crowd out the second; ``"joined"`` crops the joined tokens to ``2 * max_words_each``,
    as the official evaluation does. The paper's code writes such a caption as ``"A --> B"``;
    the separator lives only in that human-readable caption, not in the tagged token stream (no
    ``-->`` token is added).
    """
    if not isinstance(max_words_each, int) or max_words_each < 1:
        raise InputError(f"max_words_each must be a positive integer, got {max_words_each!r}")
    if crop not in ("each", "joined"):
        raise InputError(f"crop must be 'each' or 'joined', got {crop!r}")
    halves = []
    for name, text in (("first", first_tagged), ("second", second_tagged)):
        if not isinstance(text, str):
            raise InputError(f"the {name} text must be a string, got {type(text).__name__}")
        pairs = parse_tagged_tokens(text)
        if not pairs:
            raise InputError(f"the {name} text has no words: {text!r}")
        halves.extend(pairs[:max_words_each] if crop == "each" else pairs)
    return _join_tagged(halves if crop == "each" else halves[: 2 * max_words_each])


class GloveWordFeatures:
    """T2M's GloVe vectors + POS one-hots (:class:`~seqmotion.model.text.GloveTokenEncoder`, split).

    ``max_words`` is the most tokens any :meth:`encode` call may ask for.
    """

    word_dim = WORD_DIM

    def __init__(self, glove_dir: str, max_words: int = 40) -> None:
        _check_max_words(max_words)
        self.max_words = max_words
        self._encoder = GloveTokenEncoder(glove_dir, max_words)
        self.identifier = self._encoder.identifier

    def encode(self, tagged_texts: Sequence[str], max_words: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """See :meth:`WordFeatures.encode`."""
        _check_max_words(max_words)
        if max_words > self.max_words:
            raise InputError(f"these GloVe features were built for at most {self.max_words} words, got {max_words}")
        cropped = [_join_tagged(_text_tokens(text)[:max_words]) for text in check_texts(tagged_texts)]
        rows = self._encoder.encode_tokens(cropped)
        return _pad([r[:, :WORD_DIM] for r in rows], [r[:, WORD_DIM:] for r in rows])


class MiniLMWordFeatures:
    """Static word vectors from the bundled MiniLM's word-piece embedding matrix, + POS one-hots.

    A word's vector is the mean of its word-pieces' input embeddings (no [CLS]/[SEP]), projected
    on the first 300 principal axes of the whole 30522 x 384 word-piece matrix (SVD of the
    centred matrix; each axis's sign fixed so its largest-magnitude entry is positive, which makes
    the projection deterministic), then scaled so word-pieces have mean norm
    :data:`MINILM_TARGET_MEAN_NORM`. ``sos``, ``eos`` and ``unk`` are plain words here too.

    A word the tokenizer cannot spell (it yields ``[UNK]`` or nothing) is T2M's unknown word: it
    reads the ``unk`` vector and POS ``OTHER``. Every other word counts as in the vocabulary, so
    the VIP override applies to it. Pass an already loaded ``minilm`` to avoid loading it twice.
    """

    identifier = "minilm-wordpiece-pca300:v1"
    word_dim = WORD_DIM

    def __init__(self, minilm: MiniLMEncoder | None = None) -> None:
        model = (minilm if minilm is not None else MiniLMEncoder()).model
        try:
            self._tokenizer = model.tokenizer
            pieces = model[0].auto_model.get_input_embeddings().weight
        except (AttributeError, IndexError, TypeError) as exc:
            raise CheckpointError(
                f"the bundled MiniLM does not expose its tokenizer and word-piece table: {exc}"
            ) from exc
        if pieces.ndim != 2 or pieces.shape[0] < WORD_DIM or pieces.shape[1] < WORD_DIM:
            raise CheckpointError(f"MiniLM's word-piece table has shape {tuple(pieces.shape)}; need at least 300 x 300")
        self._piece_vectors = _principal_projection(pieces.detach().to("cpu", torch.float64), WORD_DIM)
        self._unknown_piece = self._tokenizer.unk_token_id
        self._vectors: dict[str, torch.Tensor | None] = {}
        unk = self.word_vector("unk")
        if unk is None:
            raise CheckpointError("the MiniLM tokenizer cannot spell 'unk'")
        self._unk = unk

    def word_vector(self, word: str) -> torch.Tensor | None:
        """The 300-d vector of one lower-case word, or None when the tokenizer cannot spell it."""
        if word not in self._vectors:
            ids = self._tokenizer.convert_tokens_to_ids(self._tokenizer.tokenize(word))
            known = bool(ids) and self._unknown_piece not in ids
            self._vectors[word] = self._piece_vectors[torch.tensor(ids)].mean(dim=0) if known else None
        return self._vectors[word]

    def encode(self, tagged_texts: Sequence[str], max_words: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """See :meth:`WordFeatures.encode`."""
        _check_max_words(max_words)
        word_rows, pos_rows = [], []
        for text in check_texts(tagged_texts):
            pairs = [("sos", "OTHER"), *_text_tokens(text)[:max_words], ("eos", "OTHER")]
            vectors, pos = [], []
            for word, tag in pairs:
                vector = self.word_vector(word)
                if vector is None:
                    # T2M: an out-of-vocabulary word reads as 'unk', and its tag is forced to OTHER.
                    vectors.append(self._unk)
                    pos.append(_OTHER)
                else:
                    vectors.append(vector)
                    pos.append(pos_index(word, tag))
            word_rows.append(torch.stack(vectors))
            pos_rows.append(nn.functional.one_hot(torch.tensor(pos), POS_DIM).float())
        return _pad(word_rows, pos_rows)


def build_word_features(kind: Literal["minilm", "glove"], glove_dir: str | None = None) -> WordFeatures:
    """``"minilm"`` (offline default) or ``"glove"`` (T2M's files in ``glove_dir``)."""
    if kind == "minilm":
        if glove_dir is not None:
            raise InputError("glove_dir is only used by the 'glove' word features")
        return MiniLMWordFeatures()
    if kind == "glove":
        if glove_dir is None:
            raise InputError("'glove' word features need glove_dir, the folder with T2M's our_vab_* files")
        return GloveWordFeatures(glove_dir)
    raise InputError(f"word features must be 'minilm' or 'glove', got {kind!r}")


def _principal_projection(matrix: torch.Tensor, dim: int) -> torch.Tensor:
    """Rows of ``matrix`` on its first ``dim`` principal axes, rescaled; float32 (V, dim)."""
    centred = matrix - matrix.mean(dim=0)
    _, _, axes = torch.linalg.svd(centred, full_matrices=False)
    axes = axes[:dim]
    # SVD fixes each axis only up to sign; pin the sign so every build gives the same vectors.
    peak = axes.abs().argmax(dim=1, keepdim=True)
    axes = axes * torch.sign(axes.gather(1, peak))
    projected = centred @ axes.T
    projected = projected * (MINILM_TARGET_MEAN_NORM / projected.norm(dim=1).mean())
    return projected.to(torch.float32)


def _text_tokens(text: str) -> list[tuple[str, str]]:
    pairs = parse_tagged_tokens(text)
    if not pairs:
        raise InputError(f"text has no words: {text!r}")
    return pairs


def _join_tagged(pairs: Sequence[tuple[str, str]]) -> str:
    # parse_tagged_tokens splits on the last '/', so "word/TAG" round-trips even if word has a '/'.
    return " ".join(f"{word}/{tag}" for word, tag in pairs)


def _check_max_words(max_words: int) -> None:
    if not isinstance(max_words, int) or isinstance(max_words, bool) or max_words < 1:
        raise InputError(f"max_words must be a positive integer, got {max_words!r}")


def _pad(word_rows: list[torch.Tensor],
         pos_rows: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    lengths = torch.tensor([r.shape[0] for r in word_rows], dtype=torch.int64)
    longest = int(lengths.max())
    words = torch.zeros(len(word_rows), longest, WORD_DIM)
    pos = torch.zeros(len(word_rows), longest, POS_DIM)
    for i, (w, p) in enumerate(zip(word_rows, pos_rows, strict=True)):
        words[i, : w.shape[0]] = w
        pos[i, : p.shape[0]] = p
    return words, pos, lengths


__all__ = [
    "MINILM_TARGET_MEAN_NORM",
    "POS_DIM",
    "WORD_DIM",
    "GloveWordFeatures",
    "MiniLMWordFeatures",
    "WordFeatures",
    "build_word_features",
    "pair_tagged_text",
    "pos_index",
]
