"""Files of a run written whole or not at all: a full disk, a kill or a second Ctrl-C mid-write never leaves a
truncated file in place of a good one."""

import contextlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any


def temporary_name(path: Path) -> Path:
    """Where :func:`write_atomically` writes ``path`` first: ``.NAME.tmp.SUFFIX`` beside it (``.model.zip.tmp.zip``;
    the suffix kept, since SB3's ``save`` appends ``.zip`` to a path without it)."""
    return path.with_name(f".{path.name}.tmp{path.suffix}")


def write_atomically(path: Path, write: Callable[[Path], Any]) -> None:
    """
    Write ``path`` whole or not at all: ``write`` writes a temporary file in the same folder (:func:`temporary_name`),
    which then replaces ``path`` in one rename. On a failure the temporary file is removed and the file of before, if
    any, is kept.

    :param path: the file to write
    :param write: writes the file it is given (e.g. ``model.save``, ``lambda file: file.write_text(text)``)
    :raises OSError: the write failed (a full disk, a folder without write permission): the message names ``path``
        and the cause
    """
    temporary = temporary_name(path)
    try:
        write(temporary)
        # On the disk before the rename: an error of the delayed write shows here, not after the good file is gone
        descriptor = os.open(temporary, os.O_RDONLY)
        try:
            os.fsync(descriptor)
        finally:
            os.close(descriptor)
        os.replace(temporary, path)
    except BaseException as error:
        with contextlib.suppress(OSError):
            temporary.unlink()
        if isinstance(error, OSError):
            cause = f"[Errno {error.errno}] {error.strerror}" if error.errno else str(error)
            raise OSError(f"cannot write {path}: {cause}; the file of before, if any, is kept") from error
        raise
