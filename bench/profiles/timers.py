"""Per-call timers of the profile scripts: the wall-clock seconds spent in chosen methods, summed by name."""

import time
from typing import Any


def timed(owner: Any, name: str, spent: dict[str, float]) -> None:
    """Wrap ``owner.name`` so that each call adds its seconds to ``spent[name]``."""
    call = getattr(owner, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        result = call(*args, **kwargs)
        spent[name] = spent.get(name, 0.0) + time.perf_counter() - start
        return result

    setattr(owner, name, wrapper)
