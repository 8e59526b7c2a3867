"""The results folder of a sweep or a battery: checked before anything runs, and written file
by file whole or not at all (a temporary file, renamed), so that a full disk never leaves a
truncated table behind."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path


class ResultsWriteError(OSError):
    """A file of the results could not be written (a full disk, a lost mount): its path and
    why. What was stored before it is kept."""

    def __init__(self, path: Path, reason: OSError) -> None:
        self.path = path
        super().__init__(reason.errno, f"cannot write {path}: {reason.strerror or reason}")


def output_folder_error(folder: Path) -> str | None:
    """Why folder cannot hold results (None: it can), found without creating it: it, or the
    nearest folder above it that exists, must take a file."""
    if folder.exists() and not folder.is_dir():
        return "a folder (it is a file)"
    existing = next(p for p in (folder, *folder.absolute().parents) if p.exists())
    if not existing.is_dir():
        return f"a folder ({existing} is a file)"
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as err:
        return f"a folder that can be written ({err.strerror or err})"
    return None


def write_text(path: Path, text: str) -> None:
    """text into path, whole (write_whole)."""
    write_whole(path, lambda partial: partial.write_text(text))


def write_bytes(path: Path, data: bytes) -> None:
    """data into path, whole (write_whole)."""
    write_whole(path, lambda partial: partial.write_bytes(data))


def write_whole(path: Path, write: Callable[[Path], object]) -> None:
    """write(partial) into path's temporary sibling, then renamed to path: path is whole, or
    as it was; ResultsWriteError where it cannot be written."""
    partial = path.with_name(f".{path.name}.part")
    try:
        write(partial)
        os.replace(partial, path)
    except OSError as err:
        partial.unlink(missing_ok=True)
        raise ResultsWriteError(path, err) from err
