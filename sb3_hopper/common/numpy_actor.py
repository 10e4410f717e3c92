"""The rollout's actor in NumPy: the stock Gaussian MLP actor of a ``PGActorCriticPolicy`` on views of its parameters."""

from collections.abc import Callable, Iterable

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor, MlpExtractor
from torch import nn
from torch.nn.modules import module as module_hooks


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0, out=x)


# Activations the NumPy rollout actor knows, by exact type (a subclass may compute something else)
_ACTIVATIONS: dict[type[nn.Module], Callable[[np.ndarray], np.ndarray]] = {nn.Tanh: np.tanh, nn.ReLU: _relu}

Layer = tuple[np.ndarray, np.ndarray] | Callable[[np.ndarray], np.ndarray]


# torch's hooks on every module (register_module_forward_hook, ...): a NumPy path would not call them
_GLOBAL_MODULE_HOOKS = tuple(
    getattr(module_hooks, name)
    for name in ("_global_forward_hooks", "_global_forward_pre_hooks", "_global_backward_hooks", "_global_backward_pre_hooks")
    if hasattr(module_hooks, name)
)


def without_hooks(modules: Iterable[nn.Module], params: Iterable[th.Tensor]) -> bool:
    """
    Whether torch would compute these modules and parameters as plain arithmetic: no forward or backward hook on
    a module (its own or torch's global ones), no gradient hook on a parameter, every parameter trainable. The
    NumPy paths compute the modules' arithmetic only, so they stand in only while this holds; it is checked at
    each use (a callback may add a hook or freeze a parameter at any step), at the cost of a few attribute reads.
    """
    if any(_GLOBAL_MODULE_HOOKS):
        return False
    for module in modules:
        if module._forward_hooks or module._forward_pre_hooks or module._backward_hooks or module._backward_pre_hooks:
            return False
    return all(param.requires_grad and not param._backward_hooks and not param._post_accumulate_grad_hooks for param in params)


def overridden(obj: object, base: type, names: Iterable[str]) -> list[str]:
    """The methods among ``names`` that ``type(obj)`` defines otherwise than ``base`` (a subclass's override)."""
    return [name for name in names if getattr(type(obj), name, None) is not getattr(base, name, None)]


def observations_as_features(policy: ActorCriticPolicy) -> bool:  # a PGActorCriticPolicy (no import: it imports this)
    """
    Whether SB3's preprocessing of the policy's observations is a cast to float32 (a Box that is not an image to be
    divided by 255), as the NumPy paths compute it: Discrete and MultiDiscrete observations are one-hot encoded,
    MultiBinary and Dict ones need more than a cast, so those take torch's path.
    """
    return isinstance(policy.observation_space, spaces.Box) and not (
        policy.normalize_images and is_image_space(policy.observation_space)
    )


def _stock_features(policy: ActorCriticPolicy) -> bool:
    """Whether the actor's features are the flattened observation cast to float32, as NumPy computes them."""
    extractor = policy.pi_features_extractor
    return (
        observations_as_features(policy)
        and isinstance(extractor, FlattenExtractor)
        and not overridden(extractor, FlattenExtractor, ("forward",))
        and type(extractor.flatten) is nn.Flatten
        and (extractor.flatten.start_dim, extractor.flatten.end_dim) == (1, -1)
    )


def _stock_layers(policy: ActorCriticPolicy) -> bool:
    """Whether the actor's latent and heads are the stock modules (exact types: a subclass may change ``forward``)."""
    extractor = policy.mlp_extractor
    heads = [policy.action_net] + ([policy.log_std_net] if policy.state_dependent_std else [])
    return (
        isinstance(extractor, MlpExtractor)
        and not overridden(extractor, MlpExtractor, ("forward", "forward_actor"))
        and type(extractor.policy_net) is nn.Sequential
        and all(type(head) is nn.Linear for head in heads)
        and all(type(module) is nn.Linear or type(module) in _ACTIVATIONS for module in extractor.policy_net)
    )


class NumpyGaussianActor:
    """
    The Gaussian actor of a ``PGActorCriticPolicy`` in NumPy, on views of its parameters (no copies).

    Built only for the stock actor (:meth:`build` checks every piece that defines the actions), so
    that it samples what the policy's ``get_distribution`` would: the same random stream and, to float
    rounding, the same actions.
    """

    def __init__(
        self,
        params: list[th.Tensor],
        layers: list[Layer],
        mean: tuple[np.ndarray, np.ndarray],
        log_std: tuple[np.ndarray, np.ndarray] | np.ndarray,
        log_std_bounds: tuple[float, float],
        action_shape: tuple[int, ...],
        mean_bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ):
        self._params = params
        self._pointers = [param.data_ptr() for param in params]
        self._modules: list[nn.Module] = []  # the modules it stands in for (set by build), checked for hooks
        self._layers = layers
        self._mean = mean
        self._log_std = log_std
        self._low, self._high = log_std_bounds
        self._action_shape = action_shape
        self._mean_bounds = mean_bounds  # (center, half range) of a squashed mean

    @classmethod
    def build(cls, policy: ActorCriticPolicy) -> "NumpyGaussianActor | None":
        """
        The NumPy actor of this policy, or None where it would not provably compute the policy's own actions:
        a Gaussian on the CPU over a flattened Box observation, with the stock features extractor, MLP
        (``Linear`` and ``Tanh``/``ReLU`` layers) and heads, all float32 with biases. The policy's own
        methods (``get_distribution``...) are checked by the policy (:meth:`PGActorCriticPolicy.stock_actor`).
        """
        if not (
            type(policy.action_dist) is DiagGaussianDistribution
            and policy.device.type == "cpu"
            and _stock_features(policy)
            and _stock_layers(policy)
        ):
            return None
        params: list[th.Tensor] = []

        def view(param: th.Tensor | None) -> np.ndarray:
            if param is None or param.dtype != th.float32:
                raise TypeError
            params.append(param)
            return param.detach().numpy()

        try:
            layers: list[Layer] = [
                (view(module.weight).T, view(module.bias)) if isinstance(module, nn.Linear) else _ACTIVATIONS[type(module)]
                for module in policy.mlp_extractor.policy_net
            ]
            action_net = policy.action_net
            assert isinstance(action_net, nn.Linear)  # checked by _stock_layers
            mean = (view(action_net.weight).T, view(action_net.bias))
            log_std_net = getattr(policy, "log_std_net", None)  # a PGActorCriticPolicy's state-dependent std head
            if policy.state_dependent_std:
                assert isinstance(log_std_net, nn.Linear)  # checked by _stock_layers
                log_std: tuple[np.ndarray, np.ndarray] | np.ndarray = (view(log_std_net.weight).T, view(log_std_net.bias))
            else:
                log_std = view(policy.log_std)
        except TypeError:  # a layer without bias, or not float32
            return None
        mean_bounds = None
        if policy.squash_mean:
            mean_bounds = (policy.mean_center.numpy(), policy.mean_scale.numpy())  # type: ignore[operator]
        actor = cls(params, layers, mean, log_std, policy._log_std_bounds, policy.action_space.shape, mean_bounds)  # type: ignore[arg-type]
        actor._modules = [*policy.pi_features_extractor.modules(), *policy.mlp_extractor.policy_net.modules(), action_net]
        if isinstance(log_std_net, nn.Linear) and policy.state_dependent_std:
            actor._modules.append(log_std_net)
        return actor if actor.valid() else None

    def valid(self) -> bool:
        """Whether the views still show the parameters (False once a parameter's storage was replaced), and torch
        would still compute them as plain arithmetic (:func:`without_hooks`)."""
        return [param.data_ptr() for param in self._params] == self._pointers and without_hooks(self._modules, ())

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        features = np.asarray(obs, dtype=np.float32).reshape(len(obs), -1)
        latent = features
        for layer in self._layers:
            latent = latent @ layer[0] + layer[1] if isinstance(layer, tuple) else layer(latent)
        mean = latent @ self._mean[0] + self._mean[1]
        if self._mean_bounds is not None:
            mean = self._mean_bounds[0] + self._mean_bounds[1] * np.tanh(mean)
        if isinstance(self._log_std, tuple):
            std = np.exp(np.minimum(np.maximum(features @ self._log_std[0] + self._log_std[1], self._low), self._high))
        else:
            std = np.exp(self._log_std)
        # torch.distributions.Normal(mean, std).sample() is mean + std * (a standard normal draw of torch's generator)
        noise = th.randn(mean.shape).numpy()
        return (mean + std * noise).reshape((-1, *self._action_shape))
