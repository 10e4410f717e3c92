"""Early checks of constructor arguments: one ValueError sentence naming the argument, its value and what is accepted."""

import math
import re
import reprlib
from itertools import islice
from typing import Any

import numpy as np
from stable_baselines3.common.type_aliases import Schedule

# The longest ``shown`` value: a message stays one readable line whatever a config file holds
SHOWN_LENGTH = 200


class _BoundedRepr(reprlib.Repr):
    """``reprlib`` limits on every container, subclasses too (the builtin repr of a subclass is unbounded)."""

    def __init__(self) -> None:
        super().__init__()
        # Three levels of six items: at most a few hundred leaves are visited, however deep or wide the value
        self.maxlevel = 3
        self.maxtuple = self.maxlist = self.maxdict = self.maxset = self.maxfrozenset = self.maxdeque = 6
        self.maxstring, self.maxother, self.maxlong = 120, 120, 40

    def repr1(self, x: Any, level: int) -> str:
        # A subclass of a container (OrderedDict, say) by its base's bounded method: reprlib would call its repr
        for kind in (dict, list, tuple, set, frozenset):
            if isinstance(x, kind) and type(x) is not kind:
                return str(getattr(self, f"repr_{kind.__name__}")(x, level))
        return str(super().repr1(x, level))

    def repr_dict(self, x: dict, level: int) -> str:
        # In insertion order, as repr shows a dict (reprlib sorts the keys)
        if not x:
            return "{}"
        if level <= 0:
            return "{...}"
        items = [
            f"{self.repr1(key, level - 1)}: {self.repr1(value, level - 1)}" for key, value in islice(x.items(), self.maxdict)
        ]
        return "{" + ", ".join(items) + (", ..." if len(x) > self.maxdict else "") + "}"


_REPR = _BoundedRepr()


def shown(value: Any) -> str:
    """
    ``repr(value)`` for an error message, bounded: nested or long values are cut (``[[1, 2, ...], ...]``), so a
    value too large to print (a YAML alias bomb of a billion items, a megabyte string) costs a line and no time.

    :param value: any value, as read from a config file or the command line
    :return: its repr, of at most ``SHOWN_LENGTH`` characters
    """
    try:
        text = _REPR.repr(value)
    except Exception:  # a repr that fails: the message still names the type
        text = f"<{type(value).__name__}>"
    return text if len(text) <= SHOWN_LENGTH else f"{text[: SHOWN_LENGTH - 3]}..."


def cut(text: str) -> str:
    """``text`` (a list of names, another error's message) cut to ``SHOWN_LENGTH`` characters, for a message."""
    return text if len(text) <= SHOWN_LENGTH else f"{text[: SHOWN_LENGTH - 3]}..."


# A number as written after 'lin_' or 'auto_': no '_' digit groups, no spaces, no 'inf' (float() takes them all, and
# SB3 and rl_zoo3 split these strings on '_')
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def parse_number(text: str) -> float | None:
    """The finite number ``text`` writes (``3e-4``, ``0.1``), or None."""
    if _NUMBER.fullmatch(text) is None:
        return None
    number = float(text)
    return number if math.isfinite(number) else None


def check_auto_coefficient(name: str, value: Any) -> None:
    """
    SAC's entropy coefficient: ``'auto'`` (learned from 1), ``'auto_<initial value>'`` (learned from a positive
    number) or a positive finite number (fixed). SB3 reads any string that starts with 'auto' as learned and its
    initial value with an unnamed ``float()`` when the model is set up: this names the argument before.

    :param name: the argument's name, for the message
    :param value: its value
    """
    accepted = "expected 'auto', 'auto_<initial value>' with a positive finite initial value, or a positive float"
    if isinstance(value, str):
        if value == "auto":
            return
        initial = parse_number(value[len("auto_") :]) if value.startswith("auto_") else None
        if initial is None or initial <= 0:
            raise ValueError(f"{name}={shown(value)} is invalid: {accepted}")
        return
    numeric = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if not (numeric and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}={shown(value)} is invalid: {accepted}")


def check_schedule(name: str, value: float | Schedule) -> None:
    """A learning rate: a positive finite number, or a schedule starting at one."""
    start = value(1.0) if callable(value) else value
    if not (isinstance(start, (int, float)) and math.isfinite(start) and start > 0):
        raise ValueError(
            f"{name}={shown(start)} is invalid: expected a positive finite number (or a schedule starting at one)"
        )


def check_range(name: str, value: float, low: float, high: float, low_open: bool) -> None:
    """A number in ``[low, high]`` (``(low, high]`` when ``low_open``)."""
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (numeric and (low < value if low_open else low <= value) and value <= high):
        interval = f"{'(' if low_open else '['}{low}, {high}]"
        raise ValueError(f"{name}={shown(value)} is out of range: accepted values are in {interval}")


def check_net_arch(value: Any) -> None:
    """
    A network's hidden layers as SB3 writes them: ``None``, a list of widths, or a dict of lists for ``pi``
    and ``vf``; each width an integer >= 1 (a width of 0 leaves a network whose output is its bias).
    """
    if value is None:
        return
    parts = list(value.values()) if isinstance(value, dict) and set(value) <= {"pi", "vf"} else [value]
    if not all(
        isinstance(part, (list, tuple))
        and all(isinstance(width, (int, np.integer)) and not isinstance(width, bool) and width >= 1 for width in part)
        for part in parts
    ):
        raise ValueError(
            f"net_arch={shown(value)} is invalid: expected None, a list of layer widths (integers >= 1) or a dict "
            "with such lists for 'pi' and 'vf'"
        )


def check_count(name: str, value: int | None) -> None:
    """An integer >= 1 (or None)."""
    if value is not None and not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1):
        raise ValueError(f"{name}={shown(value)} is invalid: expected an integer >= 1")
