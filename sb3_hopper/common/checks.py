"""Early checks of constructor arguments: one ValueError sentence naming the argument, its value and what is accepted."""

import math

import numpy as np
from stable_baselines3.common.type_aliases import Schedule


def check_schedule(name: str, value: float | Schedule) -> None:
    """A learning rate: a positive finite number, or a schedule starting at one."""
    start = value(1.0) if callable(value) else value
    if not (isinstance(start, (int, float)) and math.isfinite(start) and start > 0):
        raise ValueError(f"{name}={start!r} is invalid: expected a positive finite number (or a schedule starting at one)")


def check_range(name: str, value: float, low: float, high: float, low_open: bool) -> None:
    """A number in ``[low, high]`` (``(low, high]`` when ``low_open``)."""
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (numeric and (low < value if low_open else low <= value) and value <= high):
        interval = f"{'(' if low_open else '['}{low}, {high}]"
        raise ValueError(f"{name}={value!r} is out of range: accepted values are in {interval}")


def check_count(name: str, value: int | None) -> None:
    """An integer >= 1 (or None)."""
    if value is not None and not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1):
        raise ValueError(f"{name}={value!r} is invalid: expected an integer >= 1")
