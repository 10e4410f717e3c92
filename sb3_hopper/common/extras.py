"""Optional extras: import an optional package, or say in one sentence what needs it and how to install it."""

import importlib
from collections.abc import Sequence
from types import ModuleType


def install_command(extra: str) -> str:
    """The command that installs sb3-hopper's ``extra`` (``pip install "sb3-hopper[EXTRA]"``)."""
    return f'pip install "sb3-hopper[{extra}]"'


def missing(error: ImportError, extra: str, needed_by: str) -> ImportError:
    """The ImportError to raise for ``error``: the missing package, what needs it, the extra that installs it."""
    return ImportError(f"{needed_by} needs {error.name or 'a package'}: {install_command(extra)}")


def require(modules: str | Sequence[str], extra: str, needed_by: str) -> ModuleType:
    """
    Import ``modules`` (the last one is returned), or raise an ImportError naming the missing package, what needs it
    and the extra that installs it.

    :param modules: the module(s) to import
    :param extra: the sb3-hopper extra that installs them
    :param needed_by: what needs them, the subject of the message (e.g. ``"--backend ray"``)
    :return: the last module imported
    """
    module: ModuleType | None = None
    for name in [modules] if isinstance(modules, str) else modules:
        try:
            module = importlib.import_module(name)
        except ImportError as error:
            raise missing(error, extra, needed_by) from None
    assert module is not None
    return module
