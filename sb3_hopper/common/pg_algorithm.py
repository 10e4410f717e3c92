"""The base class of sb3_hopper's on-policy algorithms: REINFORCE with a baseline and one-step actor-critic."""

import copy
import math
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, PyTorchObs, Schedule
from stable_baselines3.common.utils import FloatSchedule, explained_variance, obs_as_tensor, update_learning_rate
from stable_baselines3.common.vec_env import VecEnv
from torch.nn import functional as F

from sb3_hopper.common.buffers import CRITIC_TARGETS, CriticTarget, PGDictRolloutBuffer, PGRolloutBuffer
from sb3_hopper.common.checks import check_count, check_range, check_schedule, shown
from sb3_hopper.common.numpy_actor import overridden
from sb3_hopper.common.numpy_update import NumpyActorCriticUpdate
from sb3_hopper.common.policies import PGActorCriticCnnPolicy, PGActorCriticPolicy, PGMultiInputActorCriticPolicy

SelfPolicyGradientAlgorithm = TypeVar("SelfPolicyGradientAlgorithm", bound="PolicyGradientAlgorithm")

SUPPORTED_ACTION_SPACES = (spaces.Box, spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary)
# Initial storage of the episode-mode buffer (steps); it doubles when an episode is longer
EPISODE_BUFFER_INITIAL_SIZE = 1024
# SB3's A2C with its defaults (n_steps=5, learn's log_interval=100) writes a logger table every 500 env.step calls:
# learn()'s default log_interval in fixed-steps mode gives about as many
A2C_STEPS_PER_TABLE = 500
# learn()'s default log_interval in episode mode (an update a rollout of complete episodes)
EPISODE_LOG_INTERVAL = 10
# desired_kl's factor of the actor's learning rate: its step (rsl_rl's 1.5) and its bounds, so that a run whose KL
# stays far from the target (a decayed schedule near its end) cannot take the rate to any size
KL_FACTOR_STEP = 1.5
KL_FACTOR_BOUNDS = (0.01, 100.0)
# The keys of the buffer's constructor that the algorithm passes itself
_BUFFER_ARGUMENTS = ("buffer_size", "observation_space", "action_space", "device", "gamma", "gae_lambda", "n_envs",
                     "critic_target", "growable")  # fmt: skip


class NonFiniteLossError(FloatingPointError):
    """A loss became NaN or infinite: training stopped before the parameters were updated with it."""


class _Episode:
    """One env's episode in flight (episode mode with several envs): its steps so far, appended at each step."""

    __slots__ = ("actions", "episode_steps", "observations", "rewards", "values")

    def __init__(self) -> None:
        self.observations: list[Any] = []
        self.actions: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.episode_steps: list[int] = []
        self.values: list[th.Tensor] = []


def _obs_batch(obs: Any, n: int, obs_shape: Any) -> Any:
    """Observations as a batch of ``n`` (a dict of batches for a Dict space)."""
    if isinstance(obs_shape, dict):
        return {key: np.asarray(obs[key]).reshape(n, *shape) for key, shape in obs_shape.items()}
    return np.asarray(obs).reshape(n, *obs_shape)


def _concatenate(batches: list[Any]) -> Any:
    """Batches of observations one after another (key by key for a Dict space)."""
    if isinstance(batches[0], dict):
        return {key: np.concatenate([batch[key] for batch in batches]) for key in batches[0]}
    return np.concatenate(batches)


def _kl_divergence(before: Any, after: Any) -> th.Tensor:
    """
    KL(before || after) of each sample, summed over the action's dimensions (and a multi-discrete action's parts).

    :param before: the torch distribution of an SB3 ``Distribution`` (its ``distribution``, a list for a
        multi-discrete action), taken before the policy's next ``get_distribution``: SB3's policy fills one
        ``Distribution`` object again at each call
    :param after: the same, after the update
    """
    parts_before, parts_after = before, after
    if not isinstance(parts_before, list):
        parts_before, parts_after = [parts_before], [parts_after]  # type: ignore[list-item]
    total = None
    for old, new in zip(parts_before, parts_after, strict=True):  # type: ignore[arg-type]
        kl = th.distributions.kl_divergence(old, new)
        kl = kl.sum(dim=-1) if kl.dim() > 1 else kl
        total = kl if total is None else total + kl
    assert total is not None
    return total


def _listens(callback: BaseCallback) -> bool:
    """Whether a callback may read ``locals`` (False for the empty callback SB3 builds from ``callback=None``)."""
    if isinstance(callback, CallbackList):
        return any(_listens(child) for child in callback.callbacks)
    return not (isinstance(callback, ConvertCallback) and callback.callback is None)


class PolicyGradientAlgorithm(OnPolicyAlgorithm):
    """
    The shared machinery of REINFORCE with a baseline, GAE-REINFORCE and one-step actor-critic:
    separate actor and critic optimizers, the critic's own fitting loop, GAE(lambda) advantages
    (lambda=1: Monte-Carlo, lambda=0: TD(0)) and two rollout units.

    Rollout unit: ``n_episodes`` complete episodes per update, or ``n_steps`` steps per env with
    bootstrapping at the cut, as SB3's A2C. Give at most one; with neither, one episode.
    With several envs in episode mode, each env's episode is gathered on its own and enters an update
    whole, once it has ended: a rollout ends at the env step where its ``n_episodes``-th episode ends
    (every episode that ends at that step comes in, so an update may hold a few more), and the episodes
    still running then go on into the next rollout, their steps so far kept. Every update is thus
    made of complete episodes and their Monte-Carlo returns, as with one env; the steps that an
    unfinished episode took before an update were sampled by the policy before it.

    Time limits: a time-limit truncation is not a termination. With ``handle_timeout_termination=True``
    (the default, as SB3's ``collect_rollouts``) the reward of the truncated step gets
    ``gamma * V(terminal_obs)``, so returns continue past the limit through the critic; with False the
    truncated step is treated as terminal (the plain episodic return, ``V = 0`` after it).
    A true termination always has ``V(s') = 0``.

    :param policy: The policy model to use (MlpPolicy, ...)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: The actor's learning rate, it can be a function
        of the current progress remaining (from 1 to 0)
    :param critic_learning_rate: The critic's learning rate, it can be a function
        of the current progress remaining (from 1 to 0)
    :param n_steps: The number of steps to run for each environment per update
        (i.e. batch size is n_steps * n_env where n_env is number of environment copies running in parallel);
        None for episode mode
    :param n_episodes: The number of complete episodes per update (episode mode, one env)
    :param gamma: Discount factor
    :param gae_lambda: Factor for trade-off of bias vs variance for Generalized Advantage Estimator.
        Equivalent to classic advantage when set to 1.
    :param critic_target: The critic's regression target: ``"lambda_return"`` (advantages + values)
        or ``"monte_carlo"`` (the discounted return ``G_t``)
    :param n_critic_updates: Number of full-batch gradient steps of the critic per update
    :param ent_coef: Entropy coefficient for the loss calculation
    :param max_grad_norm: The maximum value for the gradient clipping (None: no clipping)
    :param normalize_advantage: Whether to normalize or not the advantage (skipped for a batch of one sample)
    :param discounted_policy_gradient: Whether to multiply the policy-gradient term of step ``t`` by
        ``gamma ** t`` (Sutton & Barto's pseudocode; most implementations drop it)
    :param handle_timeout_termination: Whether to bootstrap with ``V(terminal_obs)`` on time-limit truncation
    :param desired_kl: The KL divergence of an actor update to aim at (rsl_rl's adaptive schedule): after each update
        the actor's learning rate is multiplied by 1.5 where the update's KL was below half of it and divided by 1.5
        where it was above twice it (None: the learning rate as given). The factor multiplies the schedule's value
        and stays within ``KL_FACTOR_BOUNDS``; the update then takes torch's path (it measures the KL with a second
        forward pass of the actor)
    :param ema_decay: The decay, per update, of an exponential moving average of the policy's weights that
        ``predict`` uses, and so the evaluations and a saved model (None: the weights as trained). Training is
        unchanged: the rollouts and the updates use the trained weights, as without it
    :param tau: The soft update coefficient ("Polyak update", between 0 and 1) of a target critic, a slowly moving
        copy of the critic whose values bootstrap the returns (``V(s')`` at the rollout's cut and at a time-limit
        truncation, as DDPG's and SAC's target networks); None: the critic bootstraps from itself. The baseline
        ``V(s)`` of each step stays the critic's
    :param rollout_buffer_class: Rollout buffer class to use. If ``None``, it will be automatically selected
        (``PGDictRolloutBuffer`` for Dict observations, else ``PGRolloutBuffer``); a subclass of ``PGRolloutBuffer``
    :param rollout_buffer_kwargs: Keyword arguments to pass to the rollout buffer on creation
    :param stats_window_size: Window size for the rollout logging, specifying the number of episodes to average
        the reported success rate, mean episode length, and mean reward over
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param policy_kwargs: additional arguments to be passed to the policy on creation
    :param verbose: Verbosity level: 0 for no output, 1 for info messages (such as device or wrappers used), 2 for
        debug messages
    :param seed: Seed for the pseudo random generators
    :param device: Device (cpu, cuda, ...) on which the code should be run.
        Setting it to auto, the code will be run on the GPU if possible.
    :param _init_setup_model: Whether or not to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": PGActorCriticPolicy,
        "CnnPolicy": PGActorCriticCnnPolicy,
        "MultiInputPolicy": PGMultiInputActorCriticPolicy,
    }
    # SB3's on-policy arguments (A2C's, PPO's) that these algorithms do not take, each with the reason; an argument
    # of this table is refused with its reason, where Python would say only "unexpected keyword argument".
    # use_sde and sde_sample_freq are taken with the values that turn gSDE off (False, -1)
    refused_arguments: ClassVar[dict[str, str]] = {
        "use_sde": "there is no gSDE: the Gaussian's std is a head of its own (policy_kwargs' state_dependent_std); "
        "accepted value is False",
        "sde_sample_freq": "there is no gSDE (use_sde is False); accepted value is -1",
        "vf_coef": "the critic has its own optimizer and loss: critic_learning_rate and n_critic_updates set its steps",
        "use_rms_prop": "the actor and the critic each have an optimizer of policy_kwargs' optimizer_class (Adam)",
        "rms_prop_eps": "the optimizers take policy_kwargs' optimizer_kwargs (Adam's eps=1e-5 by default)",
        "clip_range": "there is no clipped objective (PPO's): the actor takes one full-batch step an update",
        "clip_range_vf": "there is no clipped value loss (PPO's): the critic takes n_critic_updates full-batch steps",
        "n_epochs": "the actor takes one full-batch step an update and the critic n_critic_updates (PPO's epochs)",
        "batch_size": "every update is one full batch of the rollout (PPO's minibatches)",
        "target_kl": "there are no epochs to stop early (PPO's target_kl)",
    }
    _NO_OP_VALUES: ClassVar[dict[str, Any]] = {"use_sde": False, "sde_sample_freq": -1}
    policy: PGActorCriticPolicy
    rollout_buffer: PGRolloutBuffer  # type: ignore[assignment]

    def __init__(
        self,
        policy: str | type[PGActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule,
        critic_learning_rate: float | Schedule,
        n_steps: int | None,
        n_episodes: int | None,
        gamma: float,
        gae_lambda: float,
        critic_target: CriticTarget,
        n_critic_updates: int,
        ent_coef: float,
        max_grad_norm: float | None,
        normalize_advantage: bool,
        discounted_policy_gradient: bool,
        handle_timeout_termination: bool,
        desired_kl: float | None = None,
        ema_decay: float | None = None,
        tau: float | None = None,
        rollout_buffer_class: type[PGRolloutBuffer] | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        # Fail on a bad hyperparameter before an environment is built
        check_schedule("learning_rate", learning_rate)
        check_schedule("critic_learning_rate", critic_learning_rate)
        check_range("gamma", gamma, 0.0, 1.0, low_open=True)
        check_range("gae_lambda", gae_lambda, 0.0, 1.0, low_open=False)
        check_count("n_steps", n_steps)
        check_count("n_episodes", n_episodes)
        check_count("n_critic_updates", n_critic_updates)
        if n_steps is not None and n_episodes is not None:
            raise ValueError(
                f"n_steps={n_steps} and n_episodes={n_episodes} are both set: give n_steps (fixed-steps mode) "
                "or n_episodes (episode mode), not both"
            )
        if critic_target not in CRITIC_TARGETS:
            raise ValueError(f"critic_target={shown(critic_target)} is invalid: accepted values are {CRITIC_TARGETS}")
        if not (isinstance(ent_coef, (int, float)) and math.isfinite(ent_coef)):
            raise ValueError(f"ent_coef={shown(ent_coef)} is invalid: expected a finite number")
        if max_grad_norm is not None and not (isinstance(max_grad_norm, (int, float)) and max_grad_norm > 0):
            raise ValueError(f"max_grad_norm={shown(max_grad_norm)} is invalid: expected a positive number or None")
        if rollout_buffer_class is not None and not (
            isinstance(rollout_buffer_class, type) and issubclass(rollout_buffer_class, PGRolloutBuffer)
        ):
            raise ValueError(
                f"rollout_buffer_class={shown(rollout_buffer_class)} is invalid: {type(self).__name__} reads whole rollouts "
                "of complete episodes with each step's index (SB3's RolloutBuffer has neither); accepted are None (the "
                "algorithm chooses, as SB3's) or a subclass of sb3_hopper.common.buffers.PGRolloutBuffer"
            )
        if desired_kl is not None and not (
            isinstance(desired_kl, (int, float)) and not isinstance(desired_kl, bool) and 0 < desired_kl < math.inf
        ):
            raise ValueError(f"desired_kl={shown(desired_kl)} is invalid: expected a positive number or None")
        if ema_decay is not None and not (
            isinstance(ema_decay, (int, float)) and not isinstance(ema_decay, bool) and 0 < ema_decay < 1
        ):
            raise ValueError(f"ema_decay={shown(ema_decay)} is invalid: expected a number in (0, 1) or None")
        if tau is not None and not (isinstance(tau, (int, float)) and not isinstance(tau, bool) and 0 < tau <= 1):
            raise ValueError(f"tau={shown(tau)} is invalid: expected a number in (0, 1] or None (no target critic)")
        if rollout_buffer_kwargs is not None and not isinstance(rollout_buffer_kwargs, dict):
            raise ValueError(f"rollout_buffer_kwargs={shown(rollout_buffer_kwargs)} is invalid: expected a dict or None")
        taken = sorted(set(rollout_buffer_kwargs or {}) & set(_BUFFER_ARGUMENTS))
        if taken:
            raise ValueError(
                f"rollout_buffer_kwargs has {', '.join(taken)}: {type(self).__name__} passes these to the buffer itself "
                "(set the algorithm's own arguments instead)"
            )

        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps or 0,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=0.0,  # the critic has its own optimizer and loss
            max_grad_norm=max_grad_norm or 0.0,
            use_sde=False,  # no gSDE: the Gaussian's std is its own head
            sde_sample_freq=-1,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            rollout_buffer_class=rollout_buffer_class,  # type: ignore[arg-type]
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            device=device,
            seed=seed,
            _init_setup_model=False,
        )
        self.n_steps: int | None = n_steps  # type: ignore[assignment]
        # Episode mode unless n_steps is given; one episode per update by default
        self.n_episodes = None if n_steps is not None else (n_episodes or 1)
        self.critic_learning_rate = critic_learning_rate
        self.critic_target = critic_target
        self.n_critic_updates = n_critic_updates
        self.max_grad_norm: float | None = max_grad_norm  # type: ignore[assignment]
        self.normalize_advantage = normalize_advantage
        self.discounted_policy_gradient = discounted_policy_gradient
        self.handle_timeout_termination = handle_timeout_termination
        self.desired_kl = desired_kl
        # The factor of the actor's learning rate that desired_kl adapts (saved with the model)
        self.kl_lr_factor = 1.0
        self.ema_decay = ema_decay
        # The moving average of the policy's weights that predict uses (built by _setup_model where ema_decay is set)
        self.ema_policy: PGActorCriticPolicy | None = None
        self.tau = tau
        # The policy whose critic is the target critic (built by _setup_model where tau is set; its actor is unused)
        self.target_policy: PGActorCriticPolicy | None = None
        # Index of the current step in each env's episode, for the gamma ** t factor
        self._episode_steps: np.ndarray | None = None
        # The critic's gradient norm before clipping at its last step (None: not clipped), for the logger
        self._critic_grad_norm: th.Tensor | float | None = None
        # One-step updates (n_steps=1, the online actor-critic) in NumPy where that provably equals torch's update
        # (NumpyActorCriticUpdate.build); False: always torch's
        self.numpy_update = True
        self._numpy_engine: NumpyActorCriticUpdate | bool | None = None
        # Episode mode with several envs: each env's episode in flight
        self._pending: list[_Episode] = []

        if not issubclass(self.policy_class, PGActorCriticPolicy):
            raise ValueError(
                f"policy={self.policy_class.__name__} is not supported: {type(self).__name__} needs "
                f"PGActorCriticPolicy or a subclass ('MlpPolicy')"
            )
        if (
            self.env is not None
            and self.rollout_buffer_class is not None
            and isinstance(self.observation_space, spaces.Dict) != issubclass(self.rollout_buffer_class, PGDictRolloutBuffer)
        ):
            raise ValueError(
                f"rollout_buffer_class={self.rollout_buffer_class.__name__} is invalid for the observation space "
                f"{self.observation_space}: accepted are PGDictRolloutBuffer or a subclass for a Dict space, "
                "another PGRolloutBuffer for the others, or None (the algorithm chooses)"
            )
        if self.env is not None and not isinstance(self.action_space, SUPPORTED_ACTION_SPACES):
            raise ValueError(
                f"action space {self.action_space} is not supported by {type(self).__name__}: accepted spaces are "
                f"{', '.join(space.__name__ for space in SUPPORTED_ACTION_SPACES)}"
            )

        if _init_setup_model:
            self._setup_model()

    @classmethod
    def refuse_arguments(cls, kwargs: dict[str, Any]) -> None:
        """
        Refuse SB3's on-policy arguments that this class does not take (``refused_arguments``), each with the reason;
        ``use_sde=False`` and ``sde_sample_freq=-1`` are taken (they mean no gSDE).

        :param kwargs: the constructor's other keyword arguments
        """
        for name, value in kwargs.items():
            if name in cls._NO_OP_VALUES and value == cls._NO_OP_VALUES[name] and type(value) is type(cls._NO_OP_VALUES[name]):
                continue
            if name in cls.refused_arguments:
                raise ValueError(f"{name}={shown(value)} is not taken by {cls.__name__}: {cls.refused_arguments[name]}")
            raise TypeError(f"{cls.__name__}.__init__() got an unexpected keyword argument {name!r}")

    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.critic_lr_schedule = FloatSchedule(self.critic_learning_rate)
        self._numpy_engine = None
        self.set_random_seed(self.seed)

        # As SB3's _setup_model: the Dict buffer for Dict observations unless a class is given
        buffer_class: type[PGRolloutBuffer] | None = self.rollout_buffer_class  # type: ignore[assignment]
        if buffer_class is None:
            buffer_class = PGDictRolloutBuffer if isinstance(self.observation_space, spaces.Dict) else PGRolloutBuffer
        self.rollout_buffer = buffer_class(
            self.n_steps if self.n_steps is not None else EPISODE_BUFFER_INITIAL_SIZE,
            self.observation_space,
            self.action_space,
            device=self.device,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            # Episode mode with several envs: the envs' complete episodes one after another, in one column
            n_envs=self.n_envs if self.n_steps is not None else 1,
            critic_target=self.critic_target,
            growable=self.n_steps is None,
            **self.rollout_buffer_kwargs,
        )
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
        )
        self.policy = self.policy.to(self.device)
        self.critic_optimizer = self.policy.optimizer_class(  # type: ignore[call-arg]
            self.policy.critic_parameters(), lr=self.critic_lr_schedule(1), **self.policy.optimizer_kwargs
        )
        # The copies that follow the trained weights (_update_followers): the moving average, the target critic
        self.ema_policy = self._follower() if self.ema_decay is not None else None
        self.target_policy = self._follower() if self.tau is not None else None
        self._maybe_recommend_cpu("PGActorCriticPolicy")

    def _follower(self) -> PGActorCriticPolicy:
        """A copy of the policy that follows its weights: never stepped by an optimizer, no gradients, in eval mode."""
        follower = copy.deepcopy(self.policy)
        follower.optimizer = None  # type: ignore[assignment]
        follower.requires_grad_(False)
        follower.set_training_mode(False)
        return follower

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        env_reset = reset_num_timesteps or self._last_obs is None
        total_timesteps, callback = super()._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if env_reset or self._episode_steps is None or len(self._episode_steps) != self.n_envs:
            self._episode_steps = np.zeros(self.n_envs, dtype=np.int64)
            self._pending = [_Episode() for _ in range(self.n_envs)]
        return total_timesteps, callback

    def _timeouts(self, dones: np.ndarray, infos: list[dict[str, Any]]) -> list[tuple[int, np.ndarray]]:
        """The envs whose episode hit its time limit at this step, with their terminal observations."""
        return [
            (int(idx), infos[idx]["terminal_observation"])
            for idx in np.flatnonzero(dones)
            if infos[idx].get("TimeLimit.truncated", False) and infos[idx].get("terminal_observation") is not None
        ]

    def _rollout_values(
        self,
        rollout_buffer: PGRolloutBuffer,
        timeouts: list[tuple[int, int, np.ndarray]],
        last_obs: np.ndarray | dict[str, np.ndarray] | None,
        step_values: list[th.Tensor] | None = None,
    ) -> th.Tensor:
        """
        One critic pass over the whole rollout: the value of every step (into the buffer), ``gamma * V(terminal_obs)``
        added to the reward of every truncated step, and the values of ``last_obs`` (returned, for the cut; zeros
        where ``last_obs`` is None: a rollout of complete episodes has no cut).

        The critic does not change during a rollout, so these are the values a per-step pass would give
        (to float rounding: one batched matrix product instead of one per step). ``step_values`` are the
        values ``policy.forward`` gave at each step, where the rollout went through it: those are kept,
        and the pass covers the truncated and last observations only (as SB3's ``collect_rollouts``).
        """
        obs_shape = rollout_buffer.obs_shape
        n_envs = rollout_buffer.n_envs
        batches = [rollout_buffer.observations_batch()] if step_values is None else []
        bootstrap = [_obs_batch(obs, 1, obs_shape) for _, _, obs in timeouts]
        if last_obs is not None:
            bootstrap.append(_obs_batch(last_obs, n_envs, obs_shape))
        if self.target_policy is None:  # the critic's values of every row in one pass
            batches += bootstrap
        engine = self.numpy_engine() if step_values is None else None
        if not batches:
            values_np = np.zeros(0, dtype=np.float32)
            values = th.from_numpy(values_np)
        elif engine is not None:  # the observations cast to float32, as the policy's preprocessing casts a Box's
            batch = np.concatenate(batches).reshape(-1, engine.obs_dim).astype(np.float32, copy=False)
            # The rollout's rows are kept for the update's first critic step: V(s) and V(s') in one pass
            values_np = engine.values(batch, keep=rollout_buffer.pos * n_envs)
            values = th.from_numpy(values_np)
        else:
            with th.no_grad():
                values = self.policy.predict_values(obs_as_tensor(_concatenate(batches), self.device)).flatten()  # type: ignore[arg-type]
            values_np = values.cpu().numpy()
        if self.target_policy is not None and bootstrap:  # V(s') of the target critic, after the rows' V(s)
            with th.no_grad():
                observations = obs_as_tensor(_concatenate(bootstrap), self.device)  # type: ignore[arg-type]
                target_values = self.target_policy.predict_values(observations).flatten().cpu().numpy()
            values_np = np.concatenate([values_np, target_values.astype(values_np.dtype, copy=False)])
            values = th.from_numpy(values_np)
        if step_values is None:
            n_steps = rollout_buffer.pos * n_envs
            rollout_buffer.set_values(values_np[:n_steps])
        else:
            n_steps = 0
            rollout_buffer.set_values(th.cat([value.flatten() for value in step_values]).cpu().numpy())
        for offset, (step, idx, _) in enumerate(timeouts):
            rollout_buffer.rewards[step, idx] += self.gamma * values_np[n_steps + offset]
        if last_obs is None:
            return th.zeros(n_envs)
        return values[-n_envs:]

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: PGRolloutBuffer,  # type: ignore[override]
        n_rollout_steps: int,
    ) -> bool:
        """
        Collect ``n_steps`` steps per env, or ``n_episodes`` complete episodes, and fill the rollout buffer.

        Each step runs the actor only (``policy.rollout_actions``, samples of ``policy.get_distribution``);
        the critic's values of the whole rollout, of the terminal observations of truncated episodes and
        of the last observation are computed in one batch at the end (the critic does not change during
        a rollout). A policy that overrides ``forward`` is called at each step for its actions and
        values instead, as SB3's A2C calls it (``policy.rollout_through_forward``).
        Callbacks are called at every step, as SB3's; their ``locals`` hold no per-step ``values``.

        :param env: The training environment
        :param callback: Callback that will be called at each step
            (and at the beginning and end of the rollout)
        :param rollout_buffer: Buffer to fill with rollouts
        :param n_rollout_steps: Ignored: the rollout unit is ``self.n_steps`` or ``self.n_episodes``
        :return: True if function returned with at least a full rollout
            collected, False if callback terminated rollout prematurely.
        """
        assert self._last_obs is not None, "No previous observation was provided"
        assert self._episode_steps is not None
        # Switch to eval mode (this affects batch norm / dropout); skipped when already there, as
        # walking the module tree costs more than an online update's forward pass
        if self.policy.training:
            self.policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        if self.n_episodes is not None and self.n_envs > 1:
            return self._collect_episodes(env, callback, rollout_buffer)

        box = isinstance(self.action_space, spaces.Box)
        low, high = (self.action_space.low, self.action_space.high) if box else (None, None)  # type: ignore[attr-defined]
        reshape_discrete = isinstance(self.action_space, spaces.Discrete)
        listens = _listens(callback)
        timeouts: list[tuple[int, int, np.ndarray]] = []  # (step, env, terminal observation) of truncated episodes
        # A policy whose forward is overridden gives each step's actions and values, as in SB3's A2C
        step_values: list[th.Tensor] | None = [] if self.policy.rollout_through_forward else None
        n_steps = 0
        n_episodes = 0
        while True:
            if step_values is None:
                actions = self.policy.rollout_actions(self._last_obs)  # type: ignore[arg-type]
            else:
                with th.no_grad():
                    actions_tensor, values, _ = self.policy(obs_as_tensor(self._last_obs, self.device))  # type: ignore[arg-type]
                actions = actions_tensor.cpu().numpy()
                step_values.append(values)
            # Clip the actions to avoid out of bound error, as we sample from an unbounded Gaussian
            # (np.minimum/np.maximum: np.clip's Python wrapper costs more than the two ufuncs on a small batch)
            clipped_actions = actions if low is None else np.minimum(np.maximum(actions, low), high)  # type: ignore[arg-type]
            new_obs, rewards, dones, infos = env.step(clipped_actions)
            self.num_timesteps += env.num_envs

            # Give access to local variables
            if listens:
                callback.update_locals(locals())
            if not callback.on_step():
                return False

            if dones.any():
                done_envs = np.flatnonzero(dones)
                # Episode statistics are written at episode ends (SB3's Monitor): only those infos are read
                self._update_info_buffer([infos[idx] for idx in done_envs], dones[done_envs])
                n_episodes += len(done_envs)
                if self.handle_timeout_termination:
                    timeouts += [(rollout_buffer.pos, idx, obs) for idx, obs in self._timeouts(dones, infos)]
            n_steps += 1
            if reshape_discrete:
                actions = actions.reshape(-1, 1)

            rollout_buffer.add(self._last_obs, actions, rewards, self._last_episode_starts, self._episode_steps)  # type: ignore[arg-type]
            self._episode_steps += 1
            self._episode_steps[dones] = 0
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones

            if self.n_episodes is not None:
                if n_episodes >= self.n_episodes:
                    break
            elif n_steps >= self.n_steps:  # type: ignore[operator]
                break

        last_values = self._rollout_values(rollout_buffer, timeouts, new_obs, step_values)  # type: ignore[arg-type]
        rollout_buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)

        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _collect_episodes(self, env: VecEnv, callback: BaseCallback, rollout_buffer: PGRolloutBuffer) -> bool:
        """
        Episode mode with several envs: step them all until ``n_episodes`` episodes have ended, each env's steps
        gathered on its own and written to the buffer (one column) once its episode has ended, whole; the episodes
        still running go on into the next rollout. Same per-step work as :meth:`collect_rollouts` otherwise.
        """
        assert self._last_obs is not None and self._episode_steps is not None
        box = isinstance(self.action_space, spaces.Box)
        low, high = (self.action_space.low, self.action_space.high) if box else (None, None)  # type: ignore[attr-defined]
        reshape_discrete = isinstance(self.action_space, spaces.Discrete)
        dict_obs = isinstance(self.observation_space, spaces.Dict)
        listens = _listens(callback)
        through_forward = self.policy.rollout_through_forward
        timeouts: list[tuple[int, int, np.ndarray]] = []  # (buffer row, 0, terminal observation) of truncated episodes
        # The values forward gave at each step of the episodes written, in the buffer's order (through forward only)
        step_values: list[th.Tensor] | None = [] if through_forward else None
        pending = self._pending
        n_episodes = 0
        while n_episodes < self.n_episodes:  # type: ignore[operator]
            obs: Any = self._last_obs
            values = None
            if not through_forward:
                actions = self.policy.rollout_actions(obs)  # type: ignore[arg-type]
            else:
                with th.no_grad():
                    actions_tensor, values, _ = self.policy(obs_as_tensor(obs, self.device))  # type: ignore[arg-type]
                actions = actions_tensor.cpu().numpy()
            clipped_actions = actions if low is None else np.minimum(np.maximum(actions, low), high)  # type: ignore[arg-type]
            new_obs, rewards, dones, infos = env.step(clipped_actions)
            self.num_timesteps += env.num_envs

            if listens:
                callback.update_locals(locals())
            if not callback.on_step():
                return False

            for idx, episode in enumerate(pending):
                episode.observations.append({key: part[idx] for key, part in obs.items()} if dict_obs else obs[idx])  # type: ignore[union-attr]
                episode.actions.append(actions[idx])
                episode.rewards.append(rewards[idx])
                episode.episode_steps.append(int(self._episode_steps[idx]))
                if values is not None:
                    episode.values.append(values[idx])
            if dones.any():
                done_envs = np.flatnonzero(dones)
                self._update_info_buffer([infos[idx] for idx in done_envs], dones[done_envs])
                n_episodes += len(done_envs)
                truncated = dict(self._timeouts(dones, infos)) if self.handle_timeout_termination else {}
                for done in map(int, done_envs):
                    episode = pending[done]
                    observations = (
                        {key: np.stack([step[key] for step in episode.observations]) for key in obs}  # type: ignore[union-attr]
                        if dict_obs
                        else np.stack(episode.observations)
                    )
                    episode_actions = np.stack(episode.actions)
                    if reshape_discrete:
                        episode_actions = episode_actions.reshape(-1, 1)
                    rollout_buffer.add_episode(
                        observations,
                        episode_actions,
                        np.asarray(episode.rewards, dtype=np.float32),
                        np.asarray(episode.episode_steps, dtype=np.int64),
                    )
                    if done in truncated:
                        timeouts.append((rollout_buffer.pos - 1, 0, truncated[done]))
                    if step_values is not None:
                        step_values += episode.values
                    pending[done] = _Episode()
            self._episode_steps += 1
            self._episode_steps[dones] = 0
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones

        # The buffer's last step ended its episode: no cut to bootstrap
        last_values = self._rollout_values(rollout_buffer, timeouts, None, step_values)
        dones = np.ones(1, dtype=bool)
        rollout_buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)

        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def numpy_engine(self) -> NumpyActorCriticUpdate | None:
        """
        The NumPy update of one-step rollouts (``n_steps=1``), or None where ``train`` takes torch's path.

        Built at its first use where ``numpy_update`` is True and :meth:`NumpyActorCriticUpdate.build` finds the
        stock policy and Adam optimizers, and ``fit_critic``, ``_optimizer_step`` and ``_check_finite`` are
        this class's own; built again where a load or ``to()`` replaced the policy's tensors.
        """
        if not (self.numpy_update and self.n_steps == 1) or self.desired_kl is not None:
            return None
        engine = self._numpy_engine
        if engine is None or (isinstance(engine, NumpyActorCriticUpdate) and not engine.valid()):
            stock = not overridden(self, PolicyGradientAlgorithm, ("fit_critic", "_optimizer_step", "_check_finite"))
            built = stock and NumpyActorCriticUpdate.build(self.policy, self.policy.optimizer, self.critic_optimizer)
            engine = self._numpy_engine = built or False
        return engine if isinstance(engine, NumpyActorCriticUpdate) else None

    def _check_finite(self, name: str, loss: th.Tensor | float) -> None:
        value = float(loss.detach()) if isinstance(loss, th.Tensor) else float(loss)
        if not math.isfinite(value):
            raise NonFiniteLossError(
                f"{name} is {value} at update {self._n_updates + 1} (timestep {self.num_timesteps}): "
                "training stopped before the parameters were updated with it"
            )

    def _optimizer_step(self, optimizer: th.optim.Optimizer, loss: th.Tensor) -> th.Tensor | None:
        """One step of ``optimizer`` on ``loss``; the gradient's norm before clipping where it is clipped (else None)."""
        optimizer.zero_grad()
        loss.backward()
        grad_norm = None
        if self.max_grad_norm is not None:
            # Clip the gradient of the parameters this optimizer updates (the actor's or the critic's)
            params = [p for group in optimizer.param_groups for p in group["params"]]
            grad_norm = th.nn.utils.clip_grad_norm_(params, self.max_grad_norm)
        optimizer.step()
        return grad_norm

    def fit_critic(self, observations: PyTorchObs, returns: th.Tensor) -> list[th.Tensor]:
        """
        The critic's part of an update: ``n_critic_updates`` full-batch gradient steps of its MSE on ``returns``.

        :param observations: the batch's observations
        :param returns: the critic's regression targets, one per observation
        :return: the value loss before each step (detached)
        """
        value_losses = []
        for _ in range(self.n_critic_updates):
            values = self.policy.predict_values(observations).flatten()
            value_loss = F.mse_loss(values, returns)
            self._check_finite("value_loss", value_loss)
            self._critic_grad_norm = self._optimizer_step(self.critic_optimizer, value_loss)
            value_losses.append(value_loss.detach())
        return value_losses

    def train(self) -> None:
        """
        Update policy using the currently gathered rollout: one gradient step of the actor on the
        policy-gradient loss, then ``n_critic_updates`` full-batch steps of the critic on its MSE.
        One-step rollouts take the NumPy path of the same update where it applies (:meth:`numpy_engine`).
        """
        engine = self.numpy_engine()
        # Switch to train mode (this affects batch norm / dropout; the NumPy path's stock modules have neither)
        if engine is None and not self.policy.training:
            self.policy.set_training_mode(True)
        # Update optimizers learning rate
        self._update_learning_rate(self.policy.optimizer)
        if self.desired_kl is not None:
            learning_rate = self.lr_schedule(self._current_progress_remaining) * self.kl_lr_factor
            update_learning_rate(self.policy.optimizer, learning_rate)
            self.logger.record("train/learning_rate", learning_rate)
        critic_learning_rate = self.critic_lr_schedule(self._current_progress_remaining)
        update_learning_rate(self.critic_optimizer, critic_learning_rate)
        self.logger.record("train/critic_learning_rate", critic_learning_rate)
        if engine is not None:
            self._train_numpy(engine)
            self._update_followers()
            return

        data = self.rollout_buffer.get()
        actions = data.actions
        if isinstance(self.action_space, spaces.Discrete):
            # Convert discrete action from float to long
            actions = actions.long().flatten()

        advantages = data.advantages
        # A batch of one sample has no spread: normalising it would divide by zero
        if self.normalize_advantage and len(advantages) > 1:
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
        if self.discounted_policy_gradient:
            # Sutton & Barto's gamma ** t: later steps of an episode weigh less
            advantages = advantages * self.gamma ** data.episode_steps.to(advantages.dtype)

        # Actor: one step on the policy-gradient loss, the advantages held fixed
        distribution = self.policy.get_distribution(data.observations)
        log_prob = distribution.log_prob(actions)
        policy_loss = -(advantages * log_prob).mean()
        entropy = distribution.entropy()
        # Entropy loss favor exploration (approximated by -log_prob when there is no analytical form)
        entropy_loss = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
        actor_loss = policy_loss + self.ent_coef * entropy_loss
        self._check_finite("policy_loss", actor_loss)
        before = distribution.distribution  # the policy's Distribution object is filled again by the next call
        grad_norm = self._optimizer_step(self.policy.optimizer, actor_loss)
        if self.desired_kl is not None:
            self._adapt_learning_rate(before, data.observations)

        value_losses = self.fit_critic(data.observations, data.returns)

        std = None
        if self.policy.state_dependent_std:
            std = before.stddev.mean().item()  # type: ignore[union-attr]
        elif hasattr(self.policy, "log_std"):
            std = th.exp(self.policy.log_std).mean().item()
        self._record_update(
            policy_loss.item(),
            entropy_loss.item(),
            th.stack(value_losses).mean().item(),
            std,
            grad_norm,
            data.old_values.cpu().numpy(),
            data.returns.cpu().numpy(),
        )
        self._update_followers()

    def _adapt_learning_rate(self, before: Any, observations: PyTorchObs) -> None:
        """
        ``desired_kl``'s step (rsl_rl's adaptive schedule): the mean KL divergence from the actor's distribution
        ``before`` the update to the one after it, on the update's observations, and the learning rate's factor for
        the next update from it (logged as ``train/approx_kl``, PPO's key, here the exact KL, and
        ``train/kl_lr_factor``).
        """
        assert self.desired_kl is not None
        with th.no_grad():
            after = self.policy.get_distribution(observations)
            kl = _kl_divergence(before, after.distribution).mean().item()
        if kl > 2.0 * self.desired_kl:
            self.kl_lr_factor /= KL_FACTOR_STEP
        elif 0.0 < kl < 0.5 * self.desired_kl:
            self.kl_lr_factor *= KL_FACTOR_STEP
        self.kl_lr_factor = min(max(self.kl_lr_factor, KL_FACTOR_BOUNDS[0]), KL_FACTOR_BOUNDS[1])
        self.logger.record("train/approx_kl", kl)
        self.logger.record("train/kl_lr_factor", self.kl_lr_factor)

    def _update_followers(self) -> None:
        """
        After an update, the copies that follow the trained weights: ``ema_decay``'s moving average of the policy's
        weights and ``tau``'s target critic, each one step closer (Polyak: ``copy += (1 - decay) (weights - copy)``,
        ``target += tau (critic - target)``). Without either, nothing: it runs after every online update.
        """
        if self.ema_policy is None and self.target_policy is None:
            return
        with th.no_grad():
            if self.ema_policy is not None and self.ema_decay is not None:
                averaged: list[th.Tensor] = list(self.ema_policy.parameters())
                trained = [param.detach() for param in self.policy.parameters()]
                th._foreach_lerp_(averaged, trained, 1.0 - self.ema_decay)
            if self.target_policy is not None and self.tau is not None:
                target: list[th.Tensor] = list(self.target_policy.critic_parameters())
                critic = [param.detach() for param in self.policy.critic_parameters()]
                th._foreach_lerp_(target, critic, self.tau)

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """
        Get the policy action from an observation (and optional hidden state), as SB3's ``predict``: with
        ``ema_decay``, the moving average of the policy's weights acts (the model a run ends with), else the policy.

        :param observation: the input observation
        :param state: The last hidden states (can be None, used in recurrent policies)
        :param episode_start: The last masks (can be None, used in recurrent policies)
        :param deterministic: Whether or not to return deterministic actions.
        :return: the model's action and the next hidden state
        """
        policy = self.ema_policy if self.ema_policy is not None else self.policy
        return policy.predict(observation, state, episode_start, deterministic)

    def _train_numpy(self, engine: NumpyActorCriticUpdate) -> None:
        """``train`` on the rollout buffer's arrays through the NumPy update: the same losses, steps and logger keys."""
        buffer = self.rollout_buffer
        n = buffer.pos * buffer.n_envs
        observations = buffer.observations[: buffer.pos].reshape(n, -1).astype(np.float32, copy=False)
        actions = buffer.actions[: buffer.pos].reshape(n, -1).astype(np.float32, copy=False)
        advantages = buffer.advantages[: buffer.pos].reshape(n)
        returns = buffer.returns[: buffer.pos].reshape(n)
        if self.normalize_advantage and n > 1:
            advantages = (advantages - advantages.mean()) / (advantages.std(ddof=1) + 1e-8)
        if self.discounted_policy_gradient:
            episode_steps = buffer.episode_steps[: buffer.pos].reshape(n).astype(np.float32)
            advantages = advantages * np.float32(self.gamma) ** episode_steps

        policy_loss, entropy_loss, std = engine.actor_loss(observations, actions, advantages, self.ent_coef)
        self._check_finite("policy_loss", policy_loss + self.ent_coef * entropy_loss)
        grad_norm = engine.actor_step(self.max_grad_norm)

        value_losses = []
        for _ in range(self.n_critic_updates):
            value_loss = engine.critic_loss(observations, returns)
            self._check_finite("value_loss", value_loss)
            self._critic_grad_norm = engine.critic_step(self.max_grad_norm)
            value_losses.append(value_loss)
        value_loss = sum(value_losses) / len(value_losses)
        old_values = buffer.values[: buffer.pos].reshape(n)
        self._record_update(policy_loss, entropy_loss, value_loss, std, grad_norm, old_values, returns)

    def _record_update(
        self,
        policy_loss: float,
        entropy_loss: float,
        value_loss: float,
        std: float | None,
        grad_norm: th.Tensor | float | None,
        old_values: np.ndarray,
        returns: np.ndarray,
    ) -> None:
        """The logger's keys of an update (SB3's A2C's, and the critic's own)."""
        self._n_updates += 1
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if len(returns) > 1:
            self.logger.record("train/explained_variance", explained_variance(old_values, returns))
        self.logger.record("train/policy_loss", policy_loss)
        self.logger.record("train/entropy_loss", entropy_loss)
        self.logger.record("train/value_loss", value_loss)
        if std is not None:
            self.logger.record("train/std", std)
        if grad_norm is not None:  # the norms before clipping, free where the gradients are clipped
            self.logger.record("train/grad_norm", float(grad_norm))
            if self._critic_grad_norm is not None:  # the critic's last step of the update
                self.logger.record("train/critic_grad_norm", float(self._critic_grad_norm))

    def learn(
        self: SelfPolicyGradientAlgorithm,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int | None = None,
        tb_log_name: str = "",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfPolicyGradientAlgorithm:
        """
        Return a trained model (SB3's ``learn``).

        :param total_timesteps: The total number of samples (env steps) to train on
        :param callback: callback(s) called at every step with state of the algorithm.
        :param log_interval: The number of updates before logging (an update a rollout). Default: about as many
            logger tables per env step as SB3's A2C with its defaults writes (one per ``A2C_STEPS_PER_TABLE`` steps:
            ``500 // n_steps`` updates, 500 online) in fixed-steps mode, ``EPISODE_LOG_INTERVAL`` in episode mode
        :param tb_log_name: the name of the run for TensorBoard logging (default: the class name)
        :param reset_num_timesteps: whether or not to reset the current timestep number (used in logging)
        :param progress_bar: Display a progress bar using tqdm and rich.
        :return: the trained model
        """
        if log_interval is None:
            log_interval = EPISODE_LOG_INTERVAL if self.n_steps is None else max(1, A2C_STEPS_PER_TABLE // self.n_steps)
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def _excluded_save_params(self) -> list[str]:
        excluded = ["_critic_grad_norm", "_numpy_engine", "_pending", "ema_policy", "target_policy"]
        return [*super()._excluded_save_params(), *excluded]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        saved = ["policy", "policy.optimizer", "critic_optimizer"]
        saved += ["ema_policy"] if self.ema_decay is not None else []
        saved += ["target_policy"] if self.tau is not None else []
        return saved, []
