from typing import Any

import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv

from sb3_hopper.sac.preset import FIXED_ALPHA, ReportPreset, with_weight_init

__all__ = ["FIXED_ALPHA", "ReportSAC"]


class ReportSAC(ReportPreset, SAC):
    """
    SB3's Soft Actor-Critic with the report's settings as defaults: replay 1e6, gamma 0.99,
    tau 0.005 (polyak 0.995), batch 512, learning rate 3e-4, 256x256 actor and critics,
    1000 random-action start steps, no update until 500 steps are collected, then 50 gradient steps
    every 50 environment steps. ``ent_coef="auto"`` (default) tunes the temperature (the report's
    "AET"); ``ent_coef=FIXED_ALPHA`` (0.3) is the report's fixed alpha.

    The one difference from SB3's ``SAC``: SB3 uses ``learning_starts`` both as the end of the
    random-action phase and as the gate of the first update; here ``start_steps`` is the first and
    ``learning_starts`` the second. As in SB3, training happens at the end of a ``train_freq``
    rollout once more than ``learning_starts`` steps are collected: with the defaults the first 50
    gradient steps come when 550 steps are collected.

    Paper: Haarnoja et al. (2018), "Soft Actor-Critic Algorithms and Applications" (https://arxiv.org/abs/1812.05905)
    Code: SB3's SAC (https://github.com/DLR-RM/stable-baselines3); the split of start steps and
    first update follows Spinning Up's SAC (https://spinningup.openai.com)

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, ...)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: learning rate for adam optimizer,
        the same learning rate will be used for all networks (Q-Values, Actor and Value function)
        it can be a function of the current progress remaining (from 1 to 0)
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
    :param weight_init: the networks' initialisation: only ``"torch"``, PyTorch's ``nn.Linear`` default, which SB3
        draws anyway. Accepted so that one entry can name it for both engines (the SBX engine's class also takes
        ``"flax"``; ``sac_tuned.yml`` names ``"torch"``)
    :param kwargs: every other argument of SB3's ``SAC``, passed on unchanged
    """

    # The arguments and the start-steps split are ReportPreset's, shared with the SBX engine's class

    BACKEND = "sb3"

    @with_weight_init("torch")
    def __init__(
        self, policy: str | type[BasePolicy], env: GymEnv | str, *args: Any, weight_init: str = "torch", **kwargs: Any
    ):
        if weight_init != "torch":
            raise ValueError(
                f"weight_init={weight_init!r} is invalid for SB3's engine: it accepts only 'torch' (PyTorch's "
                "initialisation, which SB3 draws); 'flax' is the SBX engine's (--sac-backend sbx)"
            )
        self.weight_init = weight_init
        super().__init__(policy, env, *args, **kwargs)  # positional arguments in ReportPreset's order

    def _log_ent_coef(self) -> th.Tensor | None:
        """The learned log temperature (None with a fixed ``ent_coef``)."""
        log_ent_coef = getattr(self, "log_ent_coef", None)
        return log_ent_coef if isinstance(log_ent_coef, th.Tensor) else None

    def _snapshot(self) -> Any:
        log_ent_coef = self._log_ent_coef()
        state = {name: value.clone() for name, value in self.policy.state_dict().items()}
        return state, None if log_ent_coef is None else log_ent_coef.detach().clone()

    def _restore(self, snapshot: Any) -> None:
        state, saved = snapshot
        self.policy.load_state_dict(state)
        log_ent_coef = self._log_ent_coef()
        if log_ent_coef is not None and saved is not None:
            with th.no_grad():
                log_ent_coef.copy_(saved)

    def _finite(self) -> bool:
        log_ent_coef = self._log_ent_coef()
        tensors = [*self.policy.parameters(), *([] if log_ent_coef is None else [log_ent_coef])]
        return all(bool(th.isfinite(tensor).all()) for tensor in tensors)
