from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_hopper.common.buffers import CriticTarget, PGRolloutBuffer
from sb3_hopper.common.pg_algorithm import PolicyGradientAlgorithm
from sb3_hopper.common.policies import PGActorCriticPolicy


class Reinforce(PolicyGradientAlgorithm):
    """
    REINFORCE with a learned state-value baseline (the report's "REINFORCE without GAE").

    The advantage is ``G_t - V(s_t)`` with the Monte-Carlo return ``G_t``; the actor takes one step on
    ``-(advantage * log_prob).mean()``, then the critic is fitted to ``G_t`` by MSE with its own
    optimizer, ``n_critic_updates`` full-batch steps per update. By default one update per complete
    episode, as in the report; ``n_steps`` gives SB3-style fixed-length rollouts over several envs,
    where ``G_t`` is bootstrapped with ``V`` at the cut. On time-limit truncation ``G_t`` continues
    through ``V(terminal_obs)`` unless ``handle_timeout_termination=False``.

    Paper: Williams (1992), "Simple statistical gradient-following algorithms for connectionist
    reinforcement learning"; Sutton & Barto (2018), "Reinforcement Learning: An Introduction", 13.4
    Code: built on Stable-Baselines3 (https://github.com/DLR-RM/stable-baselines3)

    :param policy: The policy model to use (MlpPolicy, ...)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: The actor's learning rate, it can be a function
        of the current progress remaining (from 1 to 0)
    :param critic_learning_rate: The critic's learning rate, it can be a function
        of the current progress remaining (from 1 to 0)
    :param n_steps: The number of steps to run for each environment per update
        (i.e. batch size is n_steps * n_env where n_env is number of environment copies running in parallel);
        None (default) for episode mode
    :param n_episodes: The number of complete episodes per update in episode mode (one env); default 1
    :param gamma: Discount factor
    :param n_critic_updates: Number of full-batch gradient steps of the critic per update
    :param ent_coef: Entropy coefficient for the loss calculation
    :param max_grad_norm: The maximum value for the gradient clipping (None: no clipping)
    :param normalize_advantage: Whether to normalize or not the advantage (skipped for a batch of one sample)
    :param discounted_policy_gradient: Whether to multiply the policy-gradient term of step ``t`` by
        ``gamma ** t`` (Sutton & Barto's pseudocode; most implementations drop it)
    :param handle_timeout_termination: Whether to bootstrap with ``V(terminal_obs)`` on time-limit truncation
    :param desired_kl: The KL divergence of an actor update to aim at (rsl_rl's adaptive schedule): after each update
        the actor's learning rate is multiplied by 1.5 where the update's KL was below half of it and divided by 1.5
        where it was above twice it (None: the learning rate as given)
    :param ema_decay: The decay, per update, of an exponential moving average of the policy's weights that
        ``predict`` uses, and so the evaluations and a saved model (None: the weights as trained); training is unchanged
    :param tau: The soft update coefficient ("Polyak update", between 0 and 1) of a target critic whose values
        bootstrap the returns (``V(s')`` at the rollout's cut and at a time-limit truncation); None: none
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
    :param kwargs: SB3's on-policy arguments that do not apply here (``vf_coef``, ``use_rms_prop``, ``clip_range``, ...):
        each is refused with the reason (:meth:`PolicyGradientAlgorithm.refuse_arguments`)
    """

    # policy_aliases: PolicyGradientAlgorithm's, MlpPolicy, CnnPolicy and MultiInputPolicy (this subpackage's policies)
    refused_arguments: ClassVar[dict[str, str]] = {
        **PolicyGradientAlgorithm.refused_arguments,
        "gae_lambda": "Reinforce's advantage is the Monte-Carlo G_t - V(s_t): GAEReinforce takes gae_lambda",
        "critic_target": "Reinforce's critic regresses on the Monte-Carlo return G_t: GAEReinforce takes critic_target",
    }

    def __init__(
        self,
        policy: str | type[PGActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        critic_learning_rate: float | Schedule = 1e-3,
        n_steps: int | None = None,
        n_episodes: int | None = None,
        gamma: float = 0.99,
        n_critic_updates: int = 80,
        ent_coef: float = 0.0,
        max_grad_norm: float | None = None,
        normalize_advantage: bool = False,
        discounted_policy_gradient: bool = False,
        handle_timeout_termination: bool = True,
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
        **kwargs: Any,
    ):
        self.refuse_arguments(kwargs)
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            critic_learning_rate=critic_learning_rate,
            n_steps=n_steps,
            n_episodes=n_episodes,
            gamma=gamma,
            gae_lambda=1.0,  # Monte-Carlo advantage G_t - V(s_t)
            critic_target="monte_carlo",  # the critic regresses on G_t (the lambda-return for lambda=1)
            n_critic_updates=n_critic_updates,
            ent_coef=ent_coef,
            max_grad_norm=max_grad_norm,
            normalize_advantage=normalize_advantage,
            discounted_policy_gradient=discounted_policy_gradient,
            handle_timeout_termination=handle_timeout_termination,
            desired_kl=desired_kl,
            ema_decay=ema_decay,
            tau=tau,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )


class GAEReinforce(PolicyGradientAlgorithm):
    """
    REINFORCE with a learned baseline and GAE(lambda) advantages (the report's "REINFORCE with GAE").

    Same as :class:`Reinforce` except for the advantage: ``A_t = sum_l (gamma lambda)^l delta_{t+l}``
    with ``delta_t = r_t + gamma V(s_{t+1}) - V(s_t)``. The critic is still fitted to the
    Monte-Carlo return ``G_t`` (as Spinning Up's VPG); ``critic_target="lambda_return"`` fits it to
    ``A_t + V(s_t)`` instead, as SB3's A2C and PPO do.

    Paper: Schulman et al. (2015), "High-Dimensional Continuous Control Using Generalized Advantage
    Estimation" (https://arxiv.org/abs/1506.02438); Williams (1992)
    Code: built on Stable-Baselines3 (https://github.com/DLR-RM/stable-baselines3)

    :param policy: The policy model to use (MlpPolicy, ...)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: The actor's learning rate, it can be a function
        of the current progress remaining (from 1 to 0)
    :param critic_learning_rate: The critic's learning rate, it can be a function
        of the current progress remaining (from 1 to 0)
    :param n_steps: The number of steps to run for each environment per update
        (i.e. batch size is n_steps * n_env where n_env is number of environment copies running in parallel);
        None (default) for episode mode
    :param n_episodes: The number of complete episodes per update in episode mode (one env); default 1
    :param gamma: Discount factor
    :param gae_lambda: Factor for trade-off of bias vs variance for Generalized Advantage Estimator.
        Equivalent to classic advantage when set to 1.
    :param critic_target: The critic's regression target: ``"monte_carlo"`` (the discounted return ``G_t``)
        or ``"lambda_return"`` (advantages + values)
    :param n_critic_updates: Number of full-batch gradient steps of the critic per update
    :param ent_coef: Entropy coefficient for the loss calculation
    :param max_grad_norm: The maximum value for the gradient clipping (None: no clipping)
    :param normalize_advantage: Whether to normalize or not the advantage (skipped for a batch of one sample)
    :param discounted_policy_gradient: Whether to multiply the policy-gradient term of step ``t`` by
        ``gamma ** t`` (Sutton & Barto's pseudocode; most implementations drop it)
    :param handle_timeout_termination: Whether to bootstrap with ``V(terminal_obs)`` on time-limit truncation
    :param desired_kl: The KL divergence of an actor update to aim at (rsl_rl's adaptive schedule): after each update
        the actor's learning rate is multiplied by 1.5 where the update's KL was below half of it and divided by 1.5
        where it was above twice it (None: the learning rate as given)
    :param ema_decay: The decay, per update, of an exponential moving average of the policy's weights that
        ``predict`` uses, and so the evaluations and a saved model (None: the weights as trained); training is unchanged
    :param tau: The soft update coefficient ("Polyak update", between 0 and 1) of a target critic whose values
        bootstrap the returns (``V(s')`` at the rollout's cut and at a time-limit truncation); None: none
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
    :param kwargs: SB3's on-policy arguments that do not apply here (``vf_coef``, ``use_rms_prop``, ``clip_range``, ...):
        each is refused with the reason (:meth:`PolicyGradientAlgorithm.refuse_arguments`)
    """

    # policy_aliases: PolicyGradientAlgorithm's, MlpPolicy, CnnPolicy and MultiInputPolicy (this subpackage's policies)

    def __init__(
        self,
        policy: str | type[PGActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        critic_learning_rate: float | Schedule = 1e-3,
        n_steps: int | None = None,
        n_episodes: int | None = None,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        critic_target: CriticTarget = "monte_carlo",
        n_critic_updates: int = 80,
        ent_coef: float = 0.0,
        max_grad_norm: float | None = None,
        normalize_advantage: bool = False,
        discounted_policy_gradient: bool = False,
        handle_timeout_termination: bool = True,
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
        **kwargs: Any,
    ):
        self.refuse_arguments(kwargs)
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            critic_learning_rate=critic_learning_rate,
            n_steps=n_steps,
            n_episodes=n_episodes,
            gamma=gamma,
            gae_lambda=gae_lambda,
            critic_target=critic_target,
            n_critic_updates=n_critic_updates,
            ent_coef=ent_coef,
            max_grad_norm=max_grad_norm,
            normalize_advantage=normalize_advantage,
            discounted_policy_gradient=discounted_policy_gradient,
            handle_timeout_termination=handle_timeout_termination,
            desired_kl=desired_kl,
            ema_decay=ema_decay,
            tau=tau,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )
