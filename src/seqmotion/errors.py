"""Exceptions raised at the library's boundaries.

The CLI turns any :class:`SeqmotionError` into a one-line message and a non-zero exit code,
so raise these (with a message a user can act on) for bad input, never bare ``ValueError``.
"""

from __future__ import annotations


class SeqmotionError(Exception):
    """Base class for errors caused by the user's input or environment."""


class InputError(SeqmotionError):
    """An argument or array has the wrong shape, type, range or content."""


class DataFormatError(SeqmotionError):
    """A file or dataset folder is missing, malformed or inconsistent."""


class CheckpointError(SeqmotionError):
    """A checkpoint is missing, incompatible or corrupt."""


class OutputError(SeqmotionError):
    """An output could not be written (no space left, a folder removed meanwhile, permissions)."""
