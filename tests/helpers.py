"""Small helpers several test files share."""

import builtins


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
    """Make ``import module`` fail from now on, as where the package is not installed."""
    real_import = builtins.__import__

    def without(name, *args, **kwargs):
        if name == module:
            raise ImportError(f"No module named {module!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without)
