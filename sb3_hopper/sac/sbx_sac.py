"""The report's SAC on SBX (Stable-Baselines in JAX): the same preset, a compiled update. Needs the ``jax`` extra."""

from sb3_hopper.sac.preset import JAX_INSTALL, ReportPreset

try:
    from sbx import SAC as SBXSAC
except ImportError:
    raise ImportError(f"the SBX engine of the report's SAC needs sbx-rl and JAX: {JAX_INSTALL}") from None

__all__ = ["ReportSBXSAC"]


class ReportSBXSAC(ReportPreset, SBXSAC):
    """
    SBX's Soft Actor-Critic (the Stable-Baselines team's JAX port of SB3, same API) with the report's
    settings as defaults: exactly ``ReportSAC``'s arguments and start-steps split, on another engine.
    Its gradient steps are compiled by JAX (XLA): the first update costs the compilation, every later
    one a fraction of SB3's. The random streams are JAX's, so a seed gives other runs than on SB3.

    Differences from ``ReportSAC`` a user may meet: ``policy_kwargs`` are SBX's (``net_arch``,
    ``activation_fn`` as a JAX function, ``n_critics``, ...), ``device`` is ignored (JAX picks its
    own), and ``qf_learning_rate`` can give the critics their own learning rate.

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
    :param kwargs: every other argument of SBX's ``SAC``, passed on unchanged
    """

    BACKEND = "sbx"
