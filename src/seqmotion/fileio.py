"""Atomic file writing and validated array loading, shared by every writer and loader.

Writers go through :func:`atomic_write` so that a crash or a validation error never leaves
a partial file where a user (or a loader) would take it for a finished one.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from seqmotion.errors import DataFormatError, InputError, OutputError, SeqmotionError


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    Use it for writers that want a file name (ffmpeg, ``np.save``); the temporary file keeps
    the target's suffix so such tools pick the right format.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}", dir=target.parent)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp creates 0600 files, and some writers (safetensors) recreate the file the same
        # way; give the result the permissions a plain open() would.
        os.chmod(tmp, 0o666 & ~_current_umask())
        os.replace(tmp, target)
    except OSError as exc:
        # A full disk or a folder removed meanwhile: a SeqmotionError, so the API and the CLI
        # report it as one line; the partial file is removed below.
        raise OutputError(f"cannot write {target}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def remove_stale_temporaries(root: str | os.PathLike[str]) -> int:
    """Delete the temporary files a killed :func:`atomic_path` left anywhere under ``root``.

    Only call it while no other writer works in ``root`` (hold :func:`folder_lock`). Returns how
    many were removed.
    """
    removed = 0
    for path in Path(root).rglob(".*.tmp*"):
        if path.is_file() and ".tmp" in path.name:
            path.unlink()
            removed += 1
    return removed


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", encoding: str | None = "utf-8") -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; rename it onto ``path`` on success."""
    if "b" in mode:
        encoding = None
    with atomic_path(path) as tmp, open(tmp, mode, encoding=encoding) as handle:
        yield handle
        handle.flush()
        os.fsync(handle.fileno())


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8), creating the parent folder."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as handle:
        handle.write(text)


def save_npy(path: str | os.PathLike[str], array: np.ndarray) -> None:
    """``np.save`` through a temporary file, so the target is complete or absent."""
    with atomic_write(path, "wb") as handle:
        np.save(handle, np.asarray(array), allow_pickle=False)


def read_text_file(path: str | os.PathLike[str], error: type[SeqmotionError] = DataFormatError,
                   what: str = "file") -> str:
    """A UTF-8 text file's content; a missing, unreadable or non-UTF-8 file raises ``error`` (one line)."""
    p = Path(path)
    if not p.is_file():
        raise error(f"{what} not found: {p}")
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {p} is not UTF-8 text: {exc}") from None
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None


def read_json(path: str | os.PathLike[str], error: type[SeqmotionError] = DataFormatError,
              what: str = "JSON file") -> Any:
    """A UTF-8 JSON file's value; anything wrong with the file raises ``error`` (one line)."""
    text = read_text_file(path, error, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{what} {path} is not valid JSON: {exc}") from None


_NPY_MAGIC = b"\x93NUMPY"
_SIGNATURES = ((b"PK\x03\x04", "a zip archive (an .npz written by np.savez?): save one array with np.save"),
               (b"PK\x05\x06", "an empty zip archive"),
               (b"\x80", "a Python pickle, which seqmotion never loads"),
               (b"\x89HDF", "an HDF5 file"))


def _what_file_is(head: bytes) -> str:
    """A short description of a file that is not a .npy array, from its first bytes."""
    for signature, description in _SIGNATURES:
        if head.startswith(signature):
            return description
    try:
        head.decode("utf-8")
    except UnicodeDecodeError:
        return "not a .npy array (unknown binary format)"
    return "a text file, not a .npy array"


def read_npy_header(path: str | os.PathLike[str]) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype a ``.npy`` file declares, checked against the file's real size.

    Nothing is allocated: a header that claims more data than the file holds (or a zip, a
    pickle or a text file under a .npy name) is refused with a message naming what it is.
    """
    p = Path(path)
    if not p.exists():
        raise DataFormatError(f"file not found: {p}")
    if p.is_dir():
        raise DataFormatError(f"expected a .npy file but {p} is a directory")
    try:
        with p.open("rb") as handle:
            head = handle.read(len(_NPY_MAGIC))
            if head != _NPY_MAGIC:
                raise DataFormatError(f"{p} is {_what_file_is(head + handle.read(64))}")
            handle.seek(0)
            version = np.lib.format.read_magic(handle)
            if version == (1, 0):
                shape, _fortran, dtype = np.lib.format.read_array_header_1_0(handle)
            else:
                shape, _fortran, dtype = np.lib.format.read_array_header_2_0(handle)
            offset = handle.tell()
    except (ValueError, OSError, EOFError) as exc:
        raise DataFormatError(f"cannot read {p} as a .npy array: {exc}") from exc
    if dtype.hasobject:
        raise DataFormatError(f"{p} holds Python objects (a pickle inside a .npy), which seqmotion never loads")
    if dtype.kind not in "biuf":
        raise DataFormatError(f"{p} holds {dtype} values; seqmotion reads real numbers only")
    expected = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
    actual = p.stat().st_size - offset
    if expected != actual:
        raise DataFormatError(f"{p} declares shape {tuple(shape)} ({expected:,} bytes of data) but holds "
                              f"{actual:,}: the file is truncated or its header is wrong")
    return tuple(int(n) for n in shape), dtype


def load_npy(path: str | os.PathLike[str]) -> np.ndarray:
    """Load a ``.npy`` file without pickles, with a clear error for missing or bad files.

    The header is checked against the file size first (:func:`read_npy_header`), so a file
    cannot make the loader allocate more than it holds.
    """
    p = Path(path)
    read_npy_header(p)
    try:
        return np.load(p, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise DataFormatError(f"cannot read {p} as a .npy array: {exc}") from exc


def check_output_location(path: str | os.PathLike[str], kind: str) -> Path:
    """Refuse an output ``path`` (``kind`` "file" or "folder") that cannot be written, before any work.

    It must not be the wrong kind of thing, must not lie below a file, and the nearest existing
    folder must accept a new file (tried for real, so read-only mounts and /proc are caught).
    """
    if kind not in ("file", "folder"):
        raise ValueError(f"kind must be 'file' or 'folder', got {kind!r}")
    p = Path(path)
    if p.exists():
        if kind == "folder" and not p.is_dir():
            raise InputError(f"output {p} is a file, not a folder")
        if kind == "file" and p.is_dir():
            raise InputError(f"output {p} is a folder, not a file")
    probe = p if kind == "folder" and p.is_dir() else p.parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"output {p} lies below {probe}, which is a file")
    try:
        with tempfile.NamedTemporaryFile(dir=probe, prefix=".seqmotion-probe-"):
            pass
    except OSError as exc:
        raise InputError(f"cannot write output {p}: {probe} is not writable ({exc.strerror or exc})") from None
    return p


def check_joints(joints: np.ndarray, name: str = "joints", min_frames: int = 1) -> np.ndarray:
    """Validate a (T, 22, 3) joint array and return it as float64 (a new array)."""
    arr = np.asarray(joints)
    if arr.ndim != 3 or arr.shape[1:] != (22, 3):
        raise InputError(f"{name} must have shape (T, 22, 3), got {tuple(arr.shape)}")
    if arr.shape[0] < min_frames:
        raise InputError(f"{name} needs at least {min_frames} frames, got {arr.shape[0]}")
    if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise InputError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or infinite values")
    return arr.astype(np.float64)


def check_features(features: np.ndarray, name: str = "features", min_frames: int = 1) -> np.ndarray:
    """Validate a (T, 263) HumanML3D feature array and return it as float64 (a new array)."""
    arr = np.asarray(features)
    if arr.ndim != 2 or arr.shape[1] != 263:
        raise InputError(f"{name} must have shape (T, 263), got {tuple(arr.shape)}")
    if arr.shape[0] < min_frames:
        raise InputError(f"{name} needs at least {min_frames} frames, got {arr.shape[0]}")
    if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise InputError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or infinite values")
    return arr.astype(np.float64)


LOCK_FILE = ".seqmotion.lock"


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike[str], command: str) -> Iterator[Path]:
    """Hold an exclusive lock on the output ``folder`` (created if needed) while ``command`` writes.

    A second writer gets one line naming the first's pid instead of interleaving with it. The
    lock is an ``flock`` on ``LOCK_FILE`` inside the folder, so a killed writer never leaves a
    stale lock; the file is removed on exit, and so is a folder this call created if nothing
    else was written into it.
    """
    import fcntl

    root = Path(folder)
    created = not root.exists()
    root.mkdir(parents=True, exist_ok=True)
    lock = root / LOCK_FILE
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 200).decode("utf-8", "replace").strip() or "unknown"
        os.close(fd)
        raise InputError(f"{root} is being written by another seqmotion process (pid {holder}); wait for it "
                         "to finish or choose another folder") from None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()} {command}".encode())
    try:
        yield root
    finally:
        with contextlib.suppress(FileNotFoundError):
            lock.unlink()
        os.close(fd)
        if created:
            with contextlib.suppress(OSError):
                root.rmdir()  # only succeeds when the refused run left the new folder empty
