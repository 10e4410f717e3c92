"""
The update of ``PolicyGradientAlgorithm.train`` in NumPy, with the gradients written out: for one-step rollouts.

An online update (one env step per update, a batch of ``n_envs`` samples) is a few hundred
arithmetic operations on 64 x 64 matrices. Through autograd each of them costs torch's per-operation
dispatch, several microseconds (forward, backward and an Adam step of one 64 x 64 MLP: about 0.8 ms
here), which is most of an online step's time. Here the forward passes keep their activations, the
backward passes are the MLP's chain rule written out, and Adam runs on one flat vector per optimizer.

The torch tensors stay the source of truth: at its build the engine makes every parameter, its
gradient and its Adam moments views of one flat buffer per optimizer (``param.data``, ``param.grad``
and the optimizer's ``exp_avg``/``exp_avg_sq``/``step`` re-pointed there, values kept), and NumPy
updates those buffers in place. ``save``/``load``, ``predict``, callbacks and the torch update see
the same parameters and optimizer state; the torch update may take over at any time, and the engine
continues from its state. A ``load``, ``optimizer.load_state_dict`` or ``policy.to`` replaces those
tensors: :meth:`NumpyActorCriticUpdate.valid` then fails and the engine is built again.

The engine is built only where it provably computes what the torch update computes (:meth:`build`):
the stock Gaussian actor of :class:`~sb3_hopper.common.numpy_actor.NumpyGaussianActor`, the stock critic
(a ``Linear`` and ``Tanh``/``ReLU`` MLP and a ``Linear`` head over the flattened observation), both
optimizers ``th.optim.Adam`` with one parameter group and no weight decay, AMSGrad or maximize, and no
hook on a module, a parameter or an optimizer step, every parameter trainable. These are checked again
at each use (:meth:`NumpyActorCriticUpdate.valid`): a callback that changes an option, freezes a
parameter or adds a hook hands the update to torch (or rebuilds the engine with new betas or eps) at
that step. Its results equal torch's to float rounding (``tests/test_numpy_update.py`` compares
gradients, steps and whole runs).
"""

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.torch_layers import FlattenExtractor, MlpExtractor
from torch import nn
from torch.optim import optimizer as optimizer_hooks

from sb3_hopper.common.numpy_actor import observations_as_features, overridden, without_hooks

if TYPE_CHECKING:
    from sb3_hopper.common.policies import PGActorCriticPolicy

# log(sqrt(2 pi)), the constant of a Gaussian's log density (as torch.distributions.Normal)
_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
# The policy's methods that define the critic's values (the actor's are the policy's ACTOR_METHODS)
CRITIC_METHODS = ("predict_values", "extract_features")
# Adam options the engine computes (their values; any other value of these keys: no engine)
# torch's fused Adam kernel for CPU tensors (torch 2.4+), used by the flat Adam step where it exists
_FUSED_ADAM = hasattr(th, "_fused_adam_") and tuple(int(part) for part in th.__version__.split(".")[:2]) >= (2, 4)
_ADAM_DEFAULTS = {"weight_decay": 0.0, "amsgrad": False, "maximize": False, "capturable": False, "differentiable": False}


def _tanh_grad(grad: np.ndarray, output: np.ndarray, _input: np.ndarray) -> np.ndarray:
    return grad * (1.0 - output * output)


def _relu_grad(grad: np.ndarray, output: np.ndarray, _input: np.ndarray) -> np.ndarray:
    return grad * (output > 0.0)


# Exact activation types (a subclass may compute something else): forward and backward
_ACTIVATIONS: dict[type[nn.Module], tuple[Callable[[np.ndarray], np.ndarray], Callable[..., np.ndarray]]] = {
    nn.Tanh: (np.tanh, _tanh_grad),
    nn.ReLU: (lambda x: np.maximum(x, 0.0), _relu_grad),
}


class _FlatAdam:
    """
    One ``th.optim.Adam``'s parameters, gradients and moments as flat float32 buffers: the torch tensors
    (``param.data``, ``param.grad``, the state's ``exp_avg``, ``exp_avg_sq`` and ``step``) become views of them.
    """

    def __init__(self, optimizer: th.optim.Optimizer):
        self.optimizer = optimizer
        group = optimizer.param_groups[0]
        self.group = group
        self.params: list[nn.Parameter] = list(group["params"])
        self.beta1, self.beta2 = (float(beta) for beta in group["betas"])
        self.eps = float(group["eps"])
        total = sum(param.numel() for param in self.params)
        flat = {name: th.zeros(total, dtype=th.float32) for name in ("param", "grad", "exp_avg", "exp_avg_sq")}
        steps = th.zeros(len(self.params), dtype=th.float32)
        started = [len(optimizer.state[param]) > 0 for param in self.params]
        offset = 0
        for index, param in enumerate(self.params):
            size = param.numel()
            view = slice(offset, offset + size)
            flat["param"][view] = param.detach().reshape(-1)
            param.data = flat["param"][view].view_as(param)
            param.grad = flat["grad"][view].view_as(param)
            state = optimizer.state[param]
            if started[index]:
                for name in ("exp_avg", "exp_avg_sq"):
                    flat[name][view] = state[name].reshape(-1)
                steps[index] = state["step"]
            for name in ("exp_avg", "exp_avg_sq"):
                state[name] = flat[name][view].view_as(param)
            state["step"] = steps[index]  # a 0-d view, as Adam's own float32 step tensor
            offset += size
        self._state = optimizer.state
        self._pointers = [param.data_ptr() for param in self.params]
        self._ids = [id(param) for param in self.params]
        self.param, self.grad, self.exp_avg, self.exp_avg_sq = (
            flat[name].numpy() for name in ("param", "grad", "exp_avg", "exp_avg_sq")
        )
        self.steps = steps.numpy()
        # torch's fused Adam kernel on the flat tensors, where torch has it for the CPU: one pass, torch's own arithmetic
        self._fused = (flat["param"], flat["grad"], flat["exp_avg"], flat["exp_avg_sq"], steps[0]) if _FUSED_ADAM else None
        self._scratch = np.empty(total, dtype=np.float32)
        self._scratch2 = np.empty(total, dtype=np.float32)
        # Every parameter's NumPy views: the parameter and its gradient
        self.views: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        offset = 0
        for param in self.params:
            size = param.numel()
            shape = tuple(param.shape)
            self.views[id(param)] = (
                self.param[offset : offset + size].reshape(shape),
                self.grad[offset : offset + size].reshape(shape),
            )
            offset += size

    @staticmethod
    def _plain_group(optimizer: th.optim.Optimizer) -> bool:
        """One parameter group with none of the options the engine does not compute, and no step hook."""
        if len(optimizer.param_groups) != 1:
            return False
        group = optimizer.param_groups[0]
        if any(group.get(key, value) != value for key, value in _ADAM_DEFAULTS.items()):
            return False
        if group.get("decoupled_weight_decay", False) or isinstance(group["lr"], th.Tensor):
            return False
        return not (
            optimizer._optimizer_step_pre_hooks
            or optimizer._optimizer_step_post_hooks
            or optimizer_hooks._global_optimizer_pre_hooks
            or optimizer_hooks._global_optimizer_post_hooks
        )

    @staticmethod
    def supported(optimizer: th.optim.Optimizer) -> bool:
        """Whether this is an Adam the engine computes: one parameter group of float32 CPU tensors, no other option."""
        if type(optimizer) is not th.optim.Adam or not _FlatAdam._plain_group(optimizer):
            return False
        params = optimizer.param_groups[0]["params"]
        if any(p.dtype != th.float32 or p.device.type != "cpu" or not p.requires_grad for p in params):
            return False
        started = {len(optimizer.state[param]) > 0 for param in params}
        if started == {True}:
            steps = {float(optimizer.state[param]["step"]) for param in params}
            return len(steps) == 1
        return started == {False}

    def valid(self) -> bool:
        """
        Whether the torch tensors are still the views (False after a load, ``to()`` or a new state), and the
        optimizer is still the one the engine computes: its group, parameters, betas and eps as built, no option or
        step hook added since (a callback may change them at any step), every parameter trainable and hook-free.
        """
        optimizer, group = self.optimizer, self.group
        return (
            optimizer.state is self._state
            and [param.data_ptr() for param in self.params] == self._pointers
            and _FlatAdam._plain_group(optimizer)
            and optimizer.param_groups[0] is group
            and [id(param) for param in group["params"]] == self._ids
            and tuple(group["betas"]) == (self.beta1, self.beta2)
            and group["eps"] == self.eps
            and without_hooks((), self.params)
        )

    def clip(self, max_norm: float) -> float:
        """``th.nn.utils.clip_grad_norm_`` on the flat gradient: the norm before clipping."""
        norm = float(np.sqrt(np.dot(self.grad, self.grad)))
        self.grad *= min(max_norm / (norm + 1e-6), 1.0)
        return norm

    def step(self) -> None:
        """One Adam step (torch's formula, with its learning rate read from the parameter group)."""
        lr, grad, scratch, scratch2 = float(self.group["lr"]), self.grad, self._scratch, self._scratch2
        self.steps += 1.0
        if self._fused is not None:
            param, grad_t, exp_avg, exp_avg_sq, step_t = self._fused
            th._fused_adam_(  # type: ignore[attr-defined]
                [param], [grad_t], [exp_avg], [exp_avg_sq], [], [step_t], lr=lr, beta1=self.beta1, beta2=self.beta2,
                weight_decay=0.0, eps=self.eps, amsgrad=False, maximize=False,
            )  # fmt: skip
            return
        step = float(self.steps[0])
        self.exp_avg *= self.beta1
        np.multiply(grad, 1.0 - self.beta1, out=scratch)
        self.exp_avg += scratch
        self.exp_avg_sq *= self.beta2
        np.multiply(grad, grad, out=scratch)
        scratch *= 1.0 - self.beta2
        self.exp_avg_sq += scratch
        bias_correction1 = 1.0 - self.beta1**step
        bias_correction2_sqrt = math.sqrt(1.0 - self.beta2**step)
        np.sqrt(self.exp_avg_sq, out=scratch)
        scratch /= bias_correction2_sqrt
        scratch += self.eps
        np.divide(self.exp_avg, scratch, out=scratch2)
        scratch2 *= lr / bias_correction1
        self.param -= scratch2


class _Mlp:
    """A stack of ``Linear`` and activation modules on NumPy views: a forward that keeps its activations, and its backward."""

    def __init__(self, modules: Sequence[nn.Module], adam: _FlatAdam):
        # (weight, bias, weight's gradient, bias's gradient) of a Linear, (forward, backward) of an activation
        self.layers: list[Any] = []
        for module in modules:
            if type(module) is nn.Linear:
                weight, weight_grad = adam.views[id(module.weight)]
                bias, bias_grad = adam.views[id(module.bias)]
                self.layers.append((weight, bias, weight_grad, bias_grad))
            else:
                self.layers.append(_ACTIVATIONS[type(module)])

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """The output and every layer's input (the last entry is the output)."""
        cache = [x]
        for layer in self.layers:
            x = x @ layer[0].T + layer[1] if len(layer) == 4 else layer[0](x)
            cache.append(x)
        return x, cache

    def backward(self, grad: np.ndarray, cache: Sequence[Any], input_grad: bool = False) -> np.ndarray | None:
        """Write the parameters' gradients of ``sum(grad * output)`` into the flat buffer; the input's gradient if asked."""
        for index in range(len(self.layers) - 1, -1, -1):
            layer = self.layers[index]
            if len(layer) == 4:
                weight, _, weight_grad, bias_grad = layer
                np.matmul(grad.T, cache[index], out=weight_grad)
                grad.sum(axis=0, out=bias_grad)
                if index == 0 and not input_grad:
                    return None
                grad = grad @ weight
            else:
                grad = layer[1](grad, cache[index + 1], cache[index])
        return grad


def _stock_modules(modules: nn.Module) -> bool:
    return type(modules) is nn.Sequential and all(
        (type(module) is nn.Linear and module.bias is not None) or type(module) in _ACTIVATIONS for module in modules
    )


class NumpyActorCriticUpdate:
    """
    The actor's policy-gradient step and the critic's MSE steps of ``PolicyGradientAlgorithm.train``, in NumPy.

    The losses are those of ``train``: ``-(A * log pi(a|s)).mean() + ent_coef * -(entropy).mean()`` for the actor
    (a diagonal Gaussian, state-dependent or not, with or without a squashed mean) and ``((V(s) - R) ** 2).mean()``
    for the critic; each optimizer's gradient clipped to ``max_norm`` where given, then Adam.
    """

    def __init__(
        self, policy: "PGActorCriticPolicy", actor_optimizer: th.optim.Optimizer, critic_optimizer: th.optim.Optimizer
    ):
        self.policy = policy
        self.obs_dim = int(np.prod(policy.observation_space.shape))  # type: ignore[arg-type]
        self.actor_adam = _FlatAdam(actor_optimizer)
        self.critic_adam = _FlatAdam(critic_optimizer)
        self.actor = _Mlp(list(policy.mlp_extractor.policy_net), self.actor_adam)
        self.mean_head = _Mlp([policy.action_net], self.actor_adam)
        self.state_dependent_std = policy.state_dependent_std
        if self.state_dependent_std:
            self.log_std_head = _Mlp([policy.log_std_net], self.actor_adam)
        else:
            self.log_std, self.log_std_grad = self.actor_adam.views[id(policy.log_std)]
        self.log_std_low, self.log_std_high = policy._log_std_bounds
        self.mean_bounds = (policy.mean_center.numpy(), policy.mean_scale.numpy()) if policy.squash_mean else None
        self.critic = _Mlp([*policy.mlp_extractor.value_net, policy.value_net], self.critic_adam)
        # Every module the engine computes, checked for hooks at each use
        modules = [*policy.features_extractor.modules(), *policy.mlp_extractor.modules(), policy.action_net,
                   policy.value_net, *([policy.log_std_net] if self.state_dependent_std else [])]  # fmt: skip
        if not policy.share_features_extractor:
            modules += [*policy.pi_features_extractor.modules(), *policy.vf_features_extractor.modules()]
        self._modules = list(dict.fromkeys(modules))
        self._actor_cache: tuple | None = None
        self._critic_cache: tuple | None = None
        self._kept: tuple | None = None

    @classmethod
    def build(
        cls, policy: "PGActorCriticPolicy", actor_optimizer: th.optim.Optimizer, critic_optimizer: th.optim.Optimizer
    ) -> "NumpyActorCriticUpdate | None":
        """The engine of this policy and these optimizers, or None where it would not provably compute torch's update."""
        from sb3_hopper.common.policies import PGActorCriticPolicy

        if not (
            policy.stock_actor()
            # A Box observation, not an image: its features are the observation cast to float32. The other spaces
            # SB3 preprocesses (one-hot Discrete and MultiDiscrete, MultiBinary, images / 255, Dict) take torch's path
            and observations_as_features(policy)
            and not overridden(policy, PGActorCriticPolicy, (*CRITIC_METHODS, "evaluate_actions", "_split_features"))
            and type(policy.action_dist) is DiagGaussianDistribution
            and policy.device.type == "cpu"
            and type(policy.features_extractor) is FlattenExtractor
            and (policy.share_features_extractor or type(policy.vf_features_extractor) is FlattenExtractor)
            and type(policy.mlp_extractor) is MlpExtractor
            and _stock_modules(policy.mlp_extractor.policy_net)
            and _stock_modules(policy.mlp_extractor.value_net)
            and all(type(head) is nn.Linear for head in (policy.action_net, policy.value_net))
            and (not policy.state_dependent_std or type(policy.log_std_net) is nn.Linear)
            and _FlatAdam.supported(actor_optimizer)
            and _FlatAdam.supported(critic_optimizer)
        ):
            return None
        # The optimizers hold exactly the actor's and the critic's parameters (the features extractor has none)
        actor_ids = {id(param) for param in policy.actor_parameters()}
        critic_ids = {id(param) for param in policy.critic_parameters()}
        if {id(p) for p in actor_optimizer.param_groups[0]["params"]} != actor_ids or {
            id(p) for p in critic_optimizer.param_groups[0]["params"]
        } != critic_ids:
            return None
        if any(True for _ in policy.features_extractor.parameters()):
            return None
        if not without_hooks(policy.modules(), policy.parameters()):  # before the build re-points the tensors
            return None
        engine = cls(policy, actor_optimizer, critic_optimizer)
        return engine if engine.valid() else None

    def valid(self) -> bool:
        """Whether the policy's tensors are still this engine's views, and torch would still compute the update the
        engine computes (:meth:`_FlatAdam.valid`; no hook on the policy's modules)."""
        return self.actor_adam.valid() and self.critic_adam.valid() and without_hooks(self._modules, ())

    # The actor

    def actor_loss(
        self, obs: np.ndarray, actions: np.ndarray, weights: np.ndarray, ent_coef: float
    ) -> tuple[float, float, float]:
        """
        The actor's losses at the current parameters, kept for :meth:`actor_step`.

        :param obs: float32 observations, ``(n, obs_dim)``
        :param actions: the actions taken, ``(n, action_dim)``
        :param weights: the (possibly normalised or discounted) advantages, ``(n,)``
        :param ent_coef: the entropy coefficient
        :return: the policy loss, the entropy loss and the mean std
        """
        latent, latent_cache = self.actor.forward(obs)
        raw_mean, _ = self.mean_head.forward(latent)
        if self.mean_bounds is not None:
            squashed = np.tanh(raw_mean)
            mean = self.mean_bounds[0] + self.mean_bounds[1] * squashed
        else:
            squashed, mean = None, raw_mean
        if self.state_dependent_std:
            raw_log_std, _ = self.log_std_head.forward(obs)
            log_std = np.minimum(np.maximum(raw_log_std, self.log_std_low), self.log_std_high)
        else:
            raw_log_std, log_std = None, np.broadcast_to(self.log_std, mean.shape)
        inv_var = np.exp(-2.0 * log_std)
        diff = actions - mean
        scaled = diff * diff * inv_var
        n = len(obs)
        log_prob = (-0.5 * scaled - log_std).sum(axis=1) - _LOG_SQRT_2PI * mean.shape[1]
        entropy = log_std.sum(axis=1) + (0.5 + _LOG_SQRT_2PI) * mean.shape[1]
        policy_loss = -float(np.dot(weights, log_prob)) / n
        entropy_loss = -float(entropy.sum()) / n
        self._actor_cache = (obs, latent, latent_cache, squashed, raw_log_std, inv_var, diff, scaled, weights, ent_coef)
        return policy_loss, entropy_loss, float(np.exp(log_std).sum()) / log_std.size

    def actor_step(self, max_norm: float | None) -> float | None:
        """The kept actor loss's gradient, clipped to ``max_norm`` where given, and an Adam step; the norm before clipping."""
        assert self._actor_cache is not None
        obs, latent, latent_cache, squashed, raw_log_std, inv_var, diff, scaled, weights, ent_coef = self._actor_cache
        self._actor_cache = None
        n = len(obs)
        coef = (-weights / n)[:, None]  # d loss / d log_prob
        mean_grad = coef * diff * inv_var
        log_std_grad = coef * (scaled - 1.0) - ent_coef / n
        if raw_log_std is not None:
            log_std_grad *= (raw_log_std >= self.log_std_low) & (raw_log_std <= self.log_std_high)
            self.log_std_head.backward(log_std_grad, [obs, None])
        else:
            log_std_grad.sum(axis=0, out=self.log_std_grad)
        if squashed is not None:
            assert self.mean_bounds is not None
            mean_grad = mean_grad * self.mean_bounds[1] * (1.0 - squashed * squashed)
        latent_grad = self.mean_head.backward(mean_grad, [latent, None], input_grad=True)
        assert latent_grad is not None
        self.actor.backward(latent_grad, latent_cache)
        norm = self.actor_adam.clip(max_norm) if max_norm is not None else None
        self.actor_adam.step()
        return norm

    # The critic

    def _critic_version(self) -> tuple[float, list[int]]:
        # Changes with every step of the critic: the engine's own count, and torch's version counter of each
        # parameter (bumped by any in-place write through torch: the fused step, load_state_dict, copy_)
        return float(self.critic_adam.steps[0]), [param._version for param in self.critic_adam.params]

    def values(self, obs: np.ndarray, keep: int = 0) -> np.ndarray:
        """
        The critic's values of float32 observations ``(n, obs_dim)``, shape ``(n,)``.

        :param keep: keep the activations of the first ``keep`` rows: :meth:`critic_loss` on those observations
            then reuses this forward pass instead of its own while the critic has not changed
        """
        values, cache = self.critic.forward(obs)
        self._kept = (obs[:keep], [array[:keep] for array in cache], self._critic_version()) if keep else None
        return values.reshape(-1)

    def critic_loss(self, obs: np.ndarray, returns: np.ndarray) -> float:
        """The critic's MSE on ``returns`` at the current parameters, kept for :meth:`critic_step`."""
        kept, self._kept = self._kept, None
        if kept is not None and kept[2] == self._critic_version() and np.array_equal(kept[0], obs):
            cache = kept[1]  # the rollout's pass over these observations, with this critic
            values = cache[-1]
        else:
            values, cache = self.critic.forward(obs)
        error = values.reshape(-1) - returns
        self._critic_cache = (error, cache)
        return float(np.dot(error, error)) / len(error)

    def critic_step(self, max_norm: float | None) -> float | None:
        """The kept critic loss's gradient, clipped to ``max_norm`` where given, and an Adam step; the norm before clipping."""
        assert self._critic_cache is not None
        error, cache = self._critic_cache
        self._critic_cache = None
        self.critic.backward((2.0 / len(error)) * error[:, None], cache)
        norm = self.critic_adam.clip(max_norm) if max_norm is not None else None
        self.critic_adam.step()
        return norm
