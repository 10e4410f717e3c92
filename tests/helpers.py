"""Small helpers several test files share."""

import sys


def counting_random_actions(model):
    """The list that grows by one at every uniform random action ``model`` takes (its action space's ``sample``)."""
    calls = []
    original = model.action_space.sample

    def sample(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    model.action_space.sample = sample
    return calls


def hide_module(monkeypatch, module):
    """Make ``import module`` and ``importlib.import_module(module)`` fail from now on, as where the package is not
    installed (a ``None`` in ``sys.modules`` makes both raise ModuleNotFoundError)."""
    monkeypatch.setitem(sys.modules, module, None)
