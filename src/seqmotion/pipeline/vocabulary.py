"""What the model knows how to do: its actions, example phrasings, and a check for unknown texts.

A model trained on the built-in corpus can perform its 50 action families (and follow its
referential texts: "now with the other hand", "do it again", ...), and nothing else: asked to
"do a cartwheel" it makes the nearest thing it knows, usually standing still. The
:class:`ActionVocabulary` of a model folder (``vocabulary.json``) lists, per action, example
captions from the training split. A text is *known* when its sentence embedding (the bundled
MiniLM, the model's own global text encoder) has cosine similarity at least ``threshold`` with
some example; otherwise the pipeline puts a warning on the result naming the nearest action.
The examples' embeddings are stored beside them (``vocabulary.safetensors``, float16), so the
check costs one sentence embedding per text.

The threshold was chosen on the corpus's test captions (which should not be flagged) and a
labelled list of texts the corpus has no action for (``benchmarks/vocabulary_texts.tsv``);
``docs/generation.md`` has the measured false-warning rate and recall.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from seqmotion.errors import DataFormatError, InputError
from seqmotion.fileio import atomic_path, read_json, write_text

VOCABULARY_FILE = "vocabulary.json"
EMBEDDINGS_FILE = "vocabulary.safetensors"
VOCABULARY_VERSION = 1
# Cosine similarity to the nearest training example below which a text counts as unknown.
DEFAULT_THRESHOLD = 0.575
# Example captions kept per action: more examples flag fewer valid paraphrases.
EXAMPLES_PER_ACTION = 100
# A '#' duration this long (in seconds), written as a whole number, is more likely a frame count.
FRAME_COUNT_SUSPECT_SECONDS = 20

SentenceEmbedder = Callable[[Sequence[str]], np.ndarray]


@dataclasses.dataclass(frozen=True)
class VocabularyMatch:
    """How a text relates to the model's actions."""

    text: str
    nearest_action: str
    nearest_example: str
    similarity: float
    known: bool

    def warning(self) -> str | None:
        """A one-line warning for an unknown text, else None."""
        if self.known:
            return None
        return (f"{self.text!r} is not like anything the model was trained on (similarity {self.similarity:.2f} "
                f"to the nearest example); the nearest supported action is {self.nearest_action!r} "
                f"(e.g. {self.nearest_example!r}); `seqmotion actions` lists what the model can do")


@dataclasses.dataclass(frozen=True)
class ActionVocabulary:
    """Example captions per action and the similarity threshold of the unknown-text check."""

    examples: dict[str, tuple[str, ...]]
    threshold: float = DEFAULT_THRESHOLD
    # Unit embeddings (N, D) of every example in order, and the encoder that made them.
    embeddings: np.ndarray | None = dataclasses.field(default=None, compare=False, repr=False)
    encoder: str | None = None

    def __post_init__(self) -> None:
        if not self.examples or any(not texts for texts in self.examples.values()):
            raise InputError("a vocabulary needs at least one example for every action")
        count = sum(len(texts) for texts in self.examples.values())
        if self.embeddings is not None and (self.embeddings.ndim != 2 or len(self.embeddings) != count):
            raise InputError(f"vocabulary embeddings must be ({count}, D), got {self.embeddings.shape}")
        if not (isinstance(self.threshold, int | float) and math.isfinite(self.threshold)
                and -1.0 <= self.threshold <= 1.0):
            raise InputError(f"vocabulary threshold must be a number in [-1, 1], got {self.threshold!r}")

    @property
    def actions(self) -> tuple[str, ...]:
        return tuple(self.examples)

    @property
    def texts(self) -> list[str]:
        """Every example, in the order of ``embeddings``."""
        return [text for texts in self.examples.values() for text in texts]

    def with_embeddings(self, embed: SentenceEmbedder, encoder: str) -> ActionVocabulary:
        """This vocabulary with its examples embedded by ``embed`` (named ``encoder``)."""
        return dataclasses.replace(self, embeddings=_unit(embed(self.texts)), encoder=encoder)

    def save(self, folder: str | os.PathLike[str]) -> Path:
        path = Path(folder) / VOCABULARY_FILE
        data = {"version": VOCABULARY_VERSION, "threshold": self.threshold, "encoder": self.encoder,
                "examples": {action: list(texts) for action, texts in self.examples.items()}}
        if self.embeddings is not None:
            save_tensors(Path(folder) / EMBEDDINGS_FILE,
                         {"embeddings": torch.from_numpy(self.embeddings.astype(np.float16))})
        write_text(path, json.dumps(data, indent=1) + "\n")  # last: a reader sees both files or neither
        return path

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> ActionVocabulary | None:
        """The folder's vocabulary, or None when it has none (models trained before it existed)."""
        path = Path(folder) / VOCABULARY_FILE
        if not path.is_file():
            return None
        data = read_json(path, what="action vocabulary")
        if not isinstance(data, dict) or data.get("version") != VOCABULARY_VERSION:
            raise DataFormatError(f"{path}: expected a version {VOCABULARY_VERSION} vocabulary")
        examples = data.get("examples")
        if not isinstance(examples, dict) or not all(
                isinstance(v, list) and all(isinstance(t, str) for t in v) for v in examples.values()):
            raise DataFormatError(f"{path}: 'examples' must map action names to lists of texts")
        embeddings = None
        tensor_path = Path(folder) / EMBEDDINGS_FILE
        if tensor_path.is_file():
            embeddings = load_tensors(tensor_path).get("embeddings")
            if embeddings is None:
                raise DataFormatError(f"{tensor_path} has no 'embeddings' tensor")
            embeddings = embeddings.to(torch.float32).numpy()
        encoder = data.get("encoder")
        try:
            return cls({str(k): tuple(v) for k, v in examples.items()}, float(data.get("threshold", DEFAULT_THRESHOLD)),
                       embeddings, None if encoder is None else str(encoder))
        except (InputError, TypeError, ValueError) as exc:
            raise DataFormatError(f"{path}: {exc}") from None


def _unit(vectors: np.ndarray) -> np.ndarray:
    vectors = np.asarray(vectors, dtype=np.float64)
    return vectors / np.maximum(np.linalg.norm(vectors, axis=-1, keepdims=True), 1e-12)


class VocabularyChecker:
    """Matches texts against a vocabulary with a sentence embedder.

    The examples' stored embeddings are used when they come from ``encoder`` (the embedder's
    name); otherwise the examples are embedded on first use.
    """

    def __init__(self, vocabulary: ActionVocabulary, embed: SentenceEmbedder, encoder: str | None = None) -> None:
        self.vocabulary = vocabulary
        self._embed = embed
        self._texts = vocabulary.texts
        self._actions = [action for action, texts in vocabulary.examples.items() for _ in texts]
        stored = vocabulary.embeddings is not None and encoder is not None and vocabulary.encoder == encoder
        self._matrix: np.ndarray | None = _unit(vocabulary.embeddings) if stored else None

    def match(self, texts: Sequence[str]) -> list[VocabularyMatch]:
        """The nearest example (and its action) of every text, and whether the text is known."""
        if not texts:
            return []
        if self._matrix is None:
            self._matrix = _unit(self._embed(self._texts))
        similarity = _unit(self._embed([normalize_text(t) or t for t in texts])) @ self._matrix.T
        best = similarity.argmax(axis=1)
        return [VocabularyMatch(text, self._actions[b], self._texts[b], float(similarity[i, b]),
                                bool(similarity[i, b] >= self.vocabulary.threshold))
                for i, (text, b) in enumerate(zip(texts, best, strict=True))]


def save_tensors(path: Path, tensors: dict[str, torch.Tensor]) -> None:
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp))


def load_tensors(path: Path) -> dict[str, torch.Tensor]:
    try:
        return load_file(str(path))
    except (SafetensorError, OSError) as exc:
        raise DataFormatError(f"unreadable {path}: {exc}") from None


def normalize_text(text: str) -> str:
    """The form texts are compared in: trimmed, without a final full stop (captions end with one, prompts often not)."""
    return text.strip().rstrip(".").strip()


def build_vocabulary(captions: Sequence[tuple[str, str]], examples_per_action: int = EXAMPLES_PER_ACTION,
                     seed: int = 0, threshold: float = DEFAULT_THRESHOLD) -> ActionVocabulary:
    """A vocabulary from (action, caption) pairs of a training split: up to N distinct captions each.

    Captions are de-duplicated and drawn at random (``seed``) so every wording of an action has a
    chance; actions are listed in sorted order.
    """
    by_action: dict[str, list[str]] = collections.defaultdict(list)
    for action, caption in captions:
        text = normalize_text(caption)
        if text and text not in by_action[action]:
            by_action[action].append(text)
    rng = np.random.default_rng(seed)
    examples = {}
    for action in sorted(by_action):
        texts = by_action[action]
        keep = sorted(rng.permutation(len(texts))[:examples_per_action].tolist())
        examples[action] = tuple(texts[i] for i in keep)
    return ActionVocabulary(examples, threshold)


def duration_warnings(texts: Sequence[str], seconds: Sequence[float | None]) -> list[str]:
    """Warnings for ``#`` durations that look like frame counts (MoMask's ``text#52`` format)."""
    out = []
    for text, value in zip(texts, seconds, strict=True):
        if value is not None and float(value).is_integer() and value >= FRAME_COUNT_SUSPECT_SECONDS:
            out.append(f"{text!r} is given {value:g} s; durations are in seconds (if {value:g} was meant as "
                       f"frames at 20 fps, write #{value / 20:g})")
    return out
