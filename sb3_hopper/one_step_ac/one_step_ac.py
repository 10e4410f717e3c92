from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_hopper.common.buffers import PGRolloutBuffer
from sb3_hopper.common.checks import shown
from sb3_hopper.common.pg_algorithm import PolicyGradientAlgorithm
from sb3_hopper.common.policies import PGActorCriticPolicy


class OneStepActorCritic(PolicyGradientAlgorithm):
    """
    One-step actor-critic: the advantage is the TD error ``delta = r + gamma V(s') - V(s)``
    (``V(s') = 0`` on true termination), and the critic regresses on the one-step target ``r + gamma V(s')``.

    ``online=True`` updates actor and critic after every environment step (Sutton & Barto's
    incremental algorithm; with several envs, one update per ``env.step`` on the batch of their
    transitions). ``online=False`` (the report's better, "offline" variant) collects a complete
    episode, computes every TD error with the critic of that episode, then makes one update of the
    actor and ``n_critic_updates`` of the critic on the whole episode (losses are batch means).
    On time-limit truncation ``V(s')`` is ``V(terminal_obs)`` unless ``handle_timeout_termination=False``.

    Paper: Sutton & Barto (2018), "Reinforcement Learning: An Introduction", 13.5
    Code: built on Stable-Baselines3 (https://github.com/DLR-RM/stable-baselines3)

    :param policy: The policy model to use (MlpPolicy, ...)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: The actor's learning rate, it can be a function
        of the current progress remaining (from 1 to 0)
    :param critic_learning_rate: The critic's learning rate, it can be a function
        of the current progress remaining (from 1 to 0)
    :param online: Whether to update after every step (True) or at the end of every episode (False, one env)
    :param gamma: Discount factor
    :param n_critic_updates: Number of gradient steps of the critic per update
    :param ent_coef: Entropy coefficient for the loss calculation
    :param max_grad_norm: The maximum value for the gradient clipping (None: no clipping)
    :param normalize_advantage: Whether to normalize or not the advantage (skipped for a batch of one sample,
        so it has no effect online with one env)
    :param discounted_policy_gradient: Whether to multiply the policy-gradient term of step ``t`` by
        ``gamma ** t`` (the ``I`` of Sutton & Barto's pseudocode; most implementations drop it)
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
        "n_steps": "a one-step actor-critic's rollout is one step (online=True) or complete episodes (online=False); "
        "n-step bootstrapped rollouts are Reinforce(n_steps=...)",
        "n_episodes": "the offline update takes one complete episode per env that ends (online=False)",
        "gae_lambda": "its advantage is the one-step TD error (lambda=0): GAEReinforce takes gae_lambda",
        "critic_target": "its critic regresses on the one-step target r + gamma V(s')",
    }

    def __init__(
        self,
        policy: str | type[PGActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        critic_learning_rate: float | Schedule = 1e-3,
        online: bool = False,
        gamma: float = 0.99,
        n_critic_updates: int = 1,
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
        if not isinstance(online, bool):
            raise ValueError(f"online={shown(online)} is invalid: expected True (update every step) or False (every episode)")
        self.online = online
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            critic_learning_rate=critic_learning_rate,
            # Online: a one-step rollout, bootstrapped with V(s'); offline: one complete episode
            n_steps=1 if online else None,
            n_episodes=None if online else 1,
            gamma=gamma,
            gae_lambda=0.0,  # the advantage is the TD(0) error
            critic_target="lambda_return",  # with lambda=0: the one-step target r + gamma V(s')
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
