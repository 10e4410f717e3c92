"""Files of a run written whole or not at all: a full disk, a kill or a second Ctrl-C mid-write never leaves a
truncated file in place of a good one. A file is written to a temporary name beside it and renamed over its name, so
a symbolic link there is replaced, never written through, and a file hard-linked elsewhere (``cp -al``) keeps its
other names' content; :func:`own_files` does the same for a folder whose files are about to be written in place.
:func:`read_json` reads one of a run's JSON records back, bounded: a FIFO, a device or a nesting too deep for
Python's stack is an error naming what it is, never a hang, a machine's memory or a RecursionError."""

import contextlib
import functools
import json
import os
import shutil
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

# The largest JSON record of a run or a results folder read back (result.json, protocol.json, checkpoint.json,
# interrupted.json are a few kB; protocol.json of a large folder some more)
MAX_RECORD_BYTES = 16 << 20


def temporary_name(path: Path) -> Path:
    """Where :func:`write_atomically` writes ``path`` first: ``.NAME.tmp.SUFFIX`` beside it (``.model.zip.tmp.zip``;
    the suffix kept, since SB3's ``save`` appends ``.zip`` to a path without it)."""
    return path.with_name(f".{path.name}.tmp{path.suffix}")


def broken_name(path: Path) -> Path:
    """Where something that cannot be used at ``path`` is kept: ``<name>.broken-N`` beside it, the first N free."""
    index = 1
    while path.with_name(f"{path.name}.broken-{index}").exists():
        index += 1
    return path.with_name(f"{path.name}.broken-{index}")


def write_atomically(path: Path, write: Callable[[Path], Any]) -> None:
    """
    Write ``path`` whole or not at all: ``write`` writes a temporary file in the same folder (:func:`temporary_name`),
    which then replaces ``path`` in one rename. On a failure the temporary file is removed and the file of before, if
    any, is kept. The rename replaces the name itself: a symbolic link at ``path`` becomes the new file (what it led
    to is never written), and a file hard-linked under other names keeps its content there. A temporary name left
    behind (a kill mid-write, or a link in its place, as a ``cp -rs`` copy holds one) is removed first, never written
    through.

    :param path: the file to write
    :param write: writes the file it is given (e.g. ``model.save``, ``lambda file: file.write_text(text)``)
    :raises OSError: the write failed (a full disk, a folder without write permission): the message names ``path``
        and the cause
    """
    temporary = temporary_name(path)
    try:
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()  # a link's target is not touched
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


def own_files(folder: Path) -> list[Path]:
    """
    Make the files under ``folder`` its own before they are written in place (appended to, or rewritten by a library
    that opens the name): a symbolic link to a file (a ``cp -rs`` copy's) and a file hard-linked under other names (a
    ``cp -al`` copy's) are each replaced by a copy of their content (:func:`write_atomically`), a symbolic link to a
    folder by a copy of that folder, and a link that leads nowhere is removed (a write would create its target). Files
    that are the folder's own are left as they are; nothing a link leads to is written.

    :param folder: the folder (a run's), which is not itself a link
    :return: the paths replaced or removed
    :raises OSError: a copy failed (a full disk): it names the file
    """
    replaced: list[Path] = []
    for root, folders, files in os.walk(folder):  # links to folders are not followed: they are copied below
        for name in [*folders, *files]:
            path = Path(root) / name
            if path.is_symlink():
                if not path.exists():
                    path.unlink()
                elif path.is_dir():
                    copy = path.with_name(f".{name}.own.{os.getpid()}.tmp")
                    shutil.rmtree(copy, ignore_errors=True)
                    shutil.copytree(path, copy)  # the links inside followed: the copy's files are its own
                    path.unlink()
                    os.replace(copy, path)
                else:
                    write_atomically(path, functools.partial(shutil.copy2, path))  # what it leads to, copied
                replaced.append(path)
            elif path.is_file() and path.stat().st_nlink > 1:
                write_atomically(path, functools.partial(shutil.copy2, path))  # a new file: the other names keep theirs
                replaced.append(path)
    return replaced


def read_json(path: Path, limit: int = MAX_RECORD_BYTES) -> Any:
    """
    The JSON value of the file ``path``, read bounded: a regular file (a link to one is followed) of at most ``limit``
    bytes, in UTF-8, nested no deeper than Python's stack allows.

    :raises OSError: the file is missing or cannot be read (a folder: IsADirectoryError)
    :raises ValueError: it is not JSON, is nested too deep, is larger than ``limit`` or is not a regular file (a FIFO
        would block the read, a device such as ``/dev/zero`` never ends); the message says which
    """
    mode = os.stat(path).st_mode
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(21, "Is a directory", str(path))
    if not stat.S_ISREG(mode):
        raise ValueError("not a regular file (a FIFO, a device or a socket)")
    with open(path, "rb") as file:
        data = file.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"larger than {limit} bytes")
    try:
        return json.loads(data)
    except RecursionError:
        raise ValueError("nested deeper than Python's stack can read (RecursionError)") from None
    except MemoryError:
        raise ValueError("too large to read (MemoryError)") from None
