"""Policies for the policy-gradient family: an actor-critic with separate actor and critic parameters."""

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution, Distribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor, FlattenExtractor, NatureCNN
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.common.utils import obs_as_tensor
from torch import nn

from sb3_hopper.common.checks import check_net_arch
from sb3_hopper.common.numpy_actor import NumpyGaussianActor, overridden

# The policy's methods that define the rollout's actions: the NumPy actor stands in for them only where none is overridden
ACTOR_METHODS = (
    "forward",
    "get_distribution",
    "_distribution_from_features",
    "_get_action_dist_from_latent",
    "extract_features",
)


_FUSED_ADAM_ON_CPU = tuple(int(part) for part in th.__version__.split(".")[:2]) >= (2, 4)


class PGActorCriticPolicy(ActorCriticPolicy):
    """
    Actor-critic policy for REINFORCE with a baseline and one-step actor-critic.

    Differences from SB3's ``ActorCriticPolicy``:

    * For continuous actions the standard deviation depends on the state, as in the report:
      ``std = exp(clamp(W s + b, *log_std_bounds))``, a linear function of the observation
      features (the flattened, possibly normalised observation). ``W`` starts at zero and ``b`` at
      ``log_std_init``, so the initial std is ``exp(log_std_init)`` everywhere.
      ``state_dependent_std=False`` gives SB3's state-independent ``log_std`` parameter.
    * The actor and the critic are trained by different optimizers: ``self.optimizer`` holds the
      actor's parameters only (mean network, std head and, when shared, the features extractor);
      ``critic_parameters()`` lists the critic's, for the algorithm's critic optimizer. Used with
      SB3's A2C or PPO this policy would never train its critic: it is meant for sb3_hopper's algorithms.

    :param observation_space: Observation space
    :param action_space: Action space
    :param lr_schedule: Learning rate schedule of the actor (could be constant)
    :param net_arch: The specification of the policy and value networks.
    :param activation_fn: Activation function
    :param ortho_init: Whether to use or not orthogonal initialization
    :param use_sde: Not supported, must be False
    :param log_std_init: Initial value for the log standard deviation
    :param state_dependent_std: Whether the log standard deviation is a linear function of the state
        (the report's policy) or a state-independent parameter (SB3's default)
    :param log_std_bounds: Bounds ``(low, high)`` the state-dependent log standard deviation is clamped to
    :param squash_mean: Whether the Gaussian's mean is squashed into the action bounds,
        ``center + half_range * tanh(action_net(latent))`` (a Box with finite bounds only). Unsquashed, the
        mean can drift far outside the bounds, where the clipped action no longer moves with it
        (``PolicyDiagnosticsCallback``'s ``out_of_bounds``); the samples are still clipped by the algorithm
    :param features_extractor_class: Features extractor to use.
    :param features_extractor_kwargs: Keyword arguments
        to pass to the features extractor.
    :param share_features_extractor: If True, the features extractor is shared between the policy and value networks.
    :param normalize_images: Whether to normalize images or not,
         dividing by 255.0 (True by default)
    :param optimizer_class: The optimizer to use,
        ``th.optim.Adam`` by default
    :param optimizer_kwargs: Additional keyword arguments,
        excluding the learning rate, to pass to the optimizer
        (default for Adam: ``eps=1e-5`` as SB3, and ``fused=True`` with torch 2.4 or newer)
    """

    # A squashed mean's center and half range (buffers, with squash_mean only)
    mean_center: th.Tensor
    mean_scale: th.Tensor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        ortho_init: bool = True,
        use_sde: bool = False,
        log_std_init: float = 0.0,
        state_dependent_std: bool = True,
        log_std_bounds: tuple[float, float] = (-5.0, 2.0),
        squash_mean: bool = False,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        share_features_extractor: bool = True,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ):
        if optimizer_kwargs is None and optimizer_class is th.optim.Adam:
            # SB3's small eps against NaN in Adam; the fused kernel where torch has one for the CPU (2.4+):
            # the critic takes many small full-batch steps, where the per-tensor loop of Adam dominates
            optimizer_kwargs = {"eps": 1e-5}
            if _FUSED_ADAM_ON_CPU:
                optimizer_kwargs["fused"] = True
        check_net_arch(net_arch)
        if use_sde:
            raise ValueError("use_sde=True is not supported by PGActorCriticPolicy: accepted value is False")
        low, high = (float(bound) for bound in log_std_bounds)
        if not low < high:
            raise ValueError(f"log_std_bounds={log_std_bounds!r} is invalid: expected (low, high) with low < high")
        self.squash_mean = squash_mean
        if squash_mean and not (
            isinstance(action_space, spaces.Box)
            and np.all(np.isfinite(action_space.low))
            and np.all(np.isfinite(action_space.high))
        ):
            raise ValueError(
                f"squash_mean=True is invalid for the action space {action_space}: accepted is a Box with finite bounds"
            )
        # Read by _build(), which the parent constructor calls
        self._state_dependent_std = state_dependent_std
        # The rollout's actor in NumPy (rollout_actions), built at its first use
        self.fast_rollout = True
        self._fast_actor: NumpyGaussianActor | bool | None = None
        self._log_std_bounds = (low, high)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch,
            activation_fn=activation_fn,
            ortho_init=ortho_init,
            use_sde=False,
            log_std_init=log_std_init,
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=features_extractor_kwargs,
            share_features_extractor=share_features_extractor,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
        )

    def __getstate__(self) -> dict[str, Any]:
        # The fast actor holds this policy's parameters: a copy (deepcopy, pickle) builds its own
        state = self.__dict__.copy()
        state["_fast_actor"] = None
        return state

    @property
    def state_dependent_std(self) -> bool:
        """Whether the Gaussian's log std is a linear function of the state (continuous actions only)."""
        return self._state_dependent_std and isinstance(self.action_dist, DiagGaussianDistribution)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        for key in ("use_sde", "squash_output", "full_std", "use_expln"):
            data.pop(key, None)
        data.update(
            state_dependent_std=self._state_dependent_std, log_std_bounds=self._log_std_bounds, squash_mean=self.squash_mean
        )
        return data

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        if self.state_dependent_std:
            assert isinstance(self.action_dist, DiagGaussianDistribution)
            # Replace the state-independent log_std parameter by a linear head on the state
            del self.log_std
            self.log_std_net = nn.Linear(self.features_dim, self.action_dist.action_dim)
            nn.init.zeros_(self.log_std_net.weight)
            nn.init.constant_(self.log_std_net.bias, self.log_std_init)
        if self.squash_mean:
            low, high = (th.as_tensor(bound, dtype=th.float32) for bound in (self.action_space.low, self.action_space.high))  # type: ignore[attr-defined]
            self.register_buffer("mean_center", (high + low) / 2, persistent=False)
            self.register_buffer("mean_scale", (high - low) / 2, persistent=False)
        # The parent built one optimizer over every parameter: the actor's optimizer holds the actor's only
        self.optimizer = self.optimizer_class(self.actor_parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    def critic_parameters(self) -> list[nn.Parameter]:
        """The parameters of the state-value function (trained by the algorithm's critic optimizer)."""
        modules: list[nn.Module] = [self.mlp_extractor.value_net, self.value_net]
        if not self.share_features_extractor:
            modules.append(self.vf_features_extractor)
        return [param for module in modules for param in module.parameters()]

    def actor_parameters(self) -> list[nn.Parameter]:
        """The parameters of the policy (every parameter that is not the critic's)."""
        critic_ids = {id(param) for param in self.critic_parameters()}
        return [param for param in self.parameters() if id(param) not in critic_ids]

    def _distribution_from_features(self, pi_features: th.Tensor) -> Distribution:
        latent_pi = self.mlp_extractor.forward_actor(pi_features)
        if not (self.state_dependent_std or self.squash_mean):
            return self._get_action_dist_from_latent(latent_pi)  # SB3's
        mean_actions = self.action_net(latent_pi)
        if self.squash_mean:  # the mean inside the action bounds
            mean_actions = self.mean_center + self.mean_scale * th.tanh(mean_actions)
        log_std = self.log_std_net(pi_features).clamp(*self._log_std_bounds) if self.state_dependent_std else self.log_std
        return self.action_dist.proba_distribution(mean_actions, log_std)  # type: ignore[call-arg]

    def _split_features(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        features = self.extract_features(obs)
        if self.share_features_extractor:
            assert isinstance(features, th.Tensor)
            return features, features
        return features  # type: ignore[return-value]

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """
        Forward pass in all the networks (actor and critic)

        :param obs: Observation
        :param deterministic: Whether to sample or use deterministic actions
        :return: action, value and log probability of the action
        """
        pi_features, vf_features = self._split_features(obs)
        values = self.value_net(self.mlp_extractor.forward_critic(vf_features))
        distribution = self._distribution_from_features(pi_features)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        actions = actions.reshape((-1, *self.action_space.shape))  # type: ignore[misc]
        return actions, values, log_prob

    @property
    def rollout_through_forward(self) -> bool:
        """
        Whether rollouts take each step's actions and values from ``forward``, SB3's A2C/PPO contract:
        True where a subclass overrides ``forward``. Otherwise they sample through :meth:`rollout_actions`
        and the values come from ``predict_values`` over the whole rollout.
        """
        return bool(overridden(self, PGActorCriticPolicy, ("forward",)))

    def stock_actor(self) -> bool:
        """Whether none of the policy's methods that define the rollout's actions is overridden (``ACTOR_METHODS``)."""
        return not overridden(self, PGActorCriticPolicy, ACTOR_METHODS)

    def rollout_actions(self, obs: np.ndarray) -> np.ndarray:
        """
        The rollout's forward pass: sampled actions only, as a NumPy array (the values of a rollout are
        computed for all its steps at once, the log probabilities by the update, which needs their gradients).

        The actions are samples of :meth:`get_distribution`, the distribution that ``predict()`` and the
        update use. For the stock actor (a Gaussian on the CPU over a flattened Box observation, the stock
        features extractor, an MLP of ``Linear`` and ``Tanh``/``ReLU`` layers, none of ``ACTOR_METHODS``
        overridden: the default policy), the actor runs in NumPy on views of its parameters (the optimizer
        updates them in place), and the noise is drawn from torch's generator exactly as
        ``torch.distributions.Normal.sample`` draws it: the same random stream and, to float rounding, the
        same actions as ``get_distribution``, several times faster for a small batch (torch's per-operation
        dispatch costs more than the arithmetic there). ``fast_rollout = False`` forces the distribution
        path; any other policy takes it anyway.

        :param obs: Observation (as given by the env, not yet preprocessed), with a batch dimension
        :return: actions, shaped like the action space with a batch dimension
        """
        if self.fast_rollout:
            actor = self._fast_actor
            if actor is None or (isinstance(actor, NumpyGaussianActor) and not actor.valid()):
                actor = self._fast_actor = (self.stock_actor() and NumpyGaussianActor.build(self)) or False
            if isinstance(actor, NumpyGaussianActor):
                return actor(obs)
        with th.no_grad():
            actions = self.get_distribution(obs_as_tensor(obs, self.device)).get_actions()
        return actions.reshape((-1, *self.action_space.shape)).cpu().numpy()  # type: ignore[misc]

    def evaluate_actions(self, obs: PyTorchObs, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor | None]:
        """
        Evaluate actions according to the current policy,
        given the observations.

        :param obs: Observation
        :param actions: Actions
        :return: estimated value, log likelihood of taking those actions
            and entropy of the action distribution.
        """
        pi_features, vf_features = self._split_features(obs)
        distribution = self._distribution_from_features(pi_features)
        values = self.value_net(self.mlp_extractor.forward_critic(vf_features))
        return values, distribution.log_prob(actions), distribution.entropy()

    def get_distribution(self, obs: PyTorchObs) -> Distribution:
        """
        Get the current policy distribution given the observations.

        :param obs: Observation
        :return: the action distribution.
        """
        pi_features = super(ActorCriticPolicy, self).extract_features(obs, self.pi_features_extractor)
        return self._distribution_from_features(pi_features)


class PGActorCriticCnnPolicy(PGActorCriticPolicy):
    """
    :class:`PGActorCriticPolicy` for image observations (SB3's ``ActorCriticCnnPolicy``): ``NatureCNN`` features.

    The state-dependent std reads the actor's features (the CNN's output). The critic has an optimizer of its own,
    so by default the actor and the critic each have their own CNN (``share_features_extractor=False``): a shared
    one would be trained by the actor's loss only. ``share_features_extractor=True`` gives SB3's sharing.

    :param observation_space: Observation space
    :param action_space: Action space
    :param lr_schedule: Learning rate schedule of the actor (could be constant)
    :param features_extractor_class: Features extractor to use.
    :param share_features_extractor: If True, the features extractor is shared between the policy and value networks.
    :param kwargs: :class:`PGActorCriticPolicy`'s other arguments (keywords only, as SB3 passes them)
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        *,
        features_extractor_class: type[BaseFeaturesExtractor] = NatureCNN,
        share_features_extractor: bool = False,
        **kwargs: Any,
    ):
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            features_extractor_class=features_extractor_class,
            share_features_extractor=share_features_extractor,
            **kwargs,
        )


class PGMultiInputActorCriticPolicy(PGActorCriticPolicy):
    """
    :class:`PGActorCriticPolicy` for Dict observations (SB3's ``MultiInputActorCriticPolicy``): ``CombinedExtractor``
    features (a ``NatureCNN`` for each image key, the others flattened, all concatenated).

    The state-dependent std reads the actor's features. As :class:`PGActorCriticCnnPolicy`, the actor and the
    critic each have their own features extractor by default (``share_features_extractor=False``).

    :param observation_space: Observation space (a ``spaces.Dict``)
    :param action_space: Action space
    :param lr_schedule: Learning rate schedule of the actor (could be constant)
    :param features_extractor_class: Features extractor to use.
    :param share_features_extractor: If True, the features extractor is shared between the policy and value networks.
    :param kwargs: :class:`PGActorCriticPolicy`'s other arguments (keywords only, as SB3 passes them)
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        *,
        features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor,
        share_features_extractor: bool = False,
        **kwargs: Any,
    ):
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            features_extractor_class=features_extractor_class,
            share_features_extractor=share_features_extractor,
            **kwargs,
        )
