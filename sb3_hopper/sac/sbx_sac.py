"""The report's SAC on SBX (Stable-Baselines in JAX): the same preset, a compiled update. Needs the ``jax`` extra."""

from typing import Any

import numpy as np
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv

from sb3_hopper.common.extras import missing
from sb3_hopper.sac.preset import ReportPreset, with_weight_init

try:
    import jax
    import jax.numpy as jnp
    from sbx import SAC as SBXSAC
except ImportError as error:
    raise missing(error, "jax", "the SBX engine of the report's SAC") from None

__all__ = ["WEIGHT_INITS", "ReportSBXSAC", "all_finite", "torch_like_init"]

# "flax": Flax's Dense default (lecun_normal weights, zero biases); "torch": PyTorch's nn.Linear default, as SB3's SAC
WEIGHT_INITS = ("flax", "torch")


def torch_like_init(params: Any, rng: np.random.Generator) -> Any:
    """
    The parameters of Flax ``Dense`` layers drawn as PyTorch's ``nn.Linear`` draws them: weights and biases uniform in
    ``[-1/sqrt(fan_in), 1/sqrt(fan_in)]`` (``kaiming_uniform_(a=sqrt(5))`` and its bias rule). A layer is a mapping
    with a ``kernel`` of shape ``(..., fan_in, fan_out)`` and a ``bias`` (leading axes: vmapped critics).

    :param params: a Flax parameter tree
    :param rng: the generator of the draws
    :return: the same tree with every layer redrawn
    """
    if isinstance(params, dict) and "kernel" in params and "bias" in params:
        kernel, bias = params["kernel"], params["bias"]
        bound = 1.0 / np.sqrt(kernel.shape[-2])
        drawn = {
            "kernel": jnp.asarray(rng.uniform(-bound, bound, kernel.shape), dtype=kernel.dtype),
            "bias": jnp.asarray(rng.uniform(-bound, bound, bias.shape), dtype=bias.dtype),
        }
        return {**params, **drawn}
    if isinstance(params, dict):
        return {key: torch_like_init(value, rng) for key, value in params.items()}
    return params


@jax.jit
def all_finite(trees: Any) -> jax.Array:
    """Whether every leaf of ``trees`` is finite: one compiled call (and one read back) for all of them, where a check
    leaf by leaf costs a dispatch and a read back each (22 for the report's networks, after every update)."""
    leaves = jax.tree_util.tree_leaves(trees)
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(leaf)) for leaf in leaves]))


class ReportSBXSAC(ReportPreset, SBXSAC):
    """
    SBX's Soft Actor-Critic (the Stable-Baselines team's JAX port of SB3, same API) with the report's
    settings as defaults: exactly ``ReportSAC``'s arguments and start-steps split, on another engine.
    Its gradient steps are compiled by JAX (XLA): the first update costs the compilation, every later
    one a fraction of SB3's. The random streams are JAX's, so a seed gives other runs than on SB3.

    Differences from ``ReportSAC`` a user may meet: ``policy_kwargs`` are SBX's (``net_arch``,
    ``activation_fn`` as a JAX function, ``n_critics``, ...), ``device`` is ignored (JAX picks its
    own), and ``qf_learning_rate`` can give the critics their own learning rate. The networks start
    from Flax's default initialisation (lecun_normal weights, zero biases) unless ``weight_init="torch"``
    draws them as PyTorch's ``nn.Linear`` (and so SB3's SAC) does: the one systematic difference between
    the two engines' starts (docs/sac_engines.md). Flax's stays the default: with 5 seeds of each at 100k
    steps on Hopper it is the closer of the two to SB3's results (docs/results/sac_engines.md).

    Paper: Haarnoja et al. (2018), "Soft Actor-Critic Algorithms and Applications" (https://arxiv.org/abs/1812.05905)
    Code: SBX (https://github.com/araffin/sbx)

    :param policy: The policy model to use (MlpPolicy, ...)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: learning rate for adam optimizer (every network, unless ``qf_learning_rate`` is given)
    :param buffer_size: size of the replay buffer
    :param start_steps: how many steps of uniform random actions before the policy acts
    :param learning_starts: how many steps of the model to collect transitions for before learning starts
    :param batch_size: Minibatch size for each gradient update
    :param tau: the soft update coefficient ("Polyak update", between 0 and 1)
    :param gamma: the discount factor
    :param train_freq: Update the model every ``train_freq`` steps.
    :param gradient_steps: How many gradient steps to do after each rollout
    :param ent_coef: Entropy regularization coefficient: ``"auto"`` (learned, optionally ``"auto_0.1"``
        for its initial value) or a float (fixed; the report's is ``FIXED_ALPHA``)
    :param target_entropy: target entropy when learning ``ent_coef`` (``"auto"``: ``-dim(action space)``)
    :param policy_kwargs: additional arguments to be passed to the policy on creation
        (default: ``net_arch=[256, 256]``)
    :param weight_init: the networks' initialisation, ``"flax"`` (SBX's) or ``"torch"`` (PyTorch's ``nn.Linear``, SB3's)
    :param kwargs: every other argument of SBX's ``SAC``, passed on unchanged
    """

    BACKEND = "sbx"

    @with_weight_init("flax")
    def __init__(
        self, policy: str | type[BasePolicy], env: GymEnv | str, *args: Any, weight_init: str = "flax", **kwargs: Any
    ):
        if weight_init not in WEIGHT_INITS:
            raise ValueError(f"weight_init={weight_init!r} is invalid: accepted values are {WEIGHT_INITS}")
        self.weight_init = weight_init
        super().__init__(policy, env, *args, **kwargs)  # positional arguments in ReportPreset's order

    def _snapshot(self) -> Any:
        # JAX arrays are immutable: the train states themselves are the snapshot
        return self.policy.actor_state, self.policy.qf_state, self.ent_coef_state

    def _restore(self, snapshot: Any) -> None:
        self.policy.actor_state, self.policy.qf_state, self.ent_coef_state = snapshot

    def _finite(self) -> bool:
        trees = (self.policy.actor_state.params, self.policy.qf_state.params, self.policy.qf_state.target_params,
                 self.ent_coef_state.params)  # fmt: skip
        return bool(all_finite(trees))

    def _setup_model(self) -> None:
        # SBX builds the policy only when there is none: on load, the saved one is already there, trained, and must
        # not be drawn again
        built_here = getattr(self, "policy", None) is None
        super()._setup_model()
        if self.weight_init == "torch" and built_here:
            rng = np.random.default_rng(self.seed)
            policy = self.policy
            policy.actor_state = policy.actor_state.replace(params=torch_like_init(policy.actor_state.params, rng))
            qf_params = torch_like_init(policy.qf_state.params, rng)
            policy.qf_state = policy.qf_state.replace(params=qf_params, target_params=qf_params)
