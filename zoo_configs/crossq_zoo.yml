# SBX's CrossQ with rl_zoo3's own hyperparameters: the same-protocol anchor of SAC at 100k steps (issue 47), labelled
# CrossQ, not SAC. Each v4 entry and the Pendulum-v1 entry is a verbatim copy of the entry of the same id in rl_zoo3
# 2.9.2's hyperparams/crossq.yml (tests/test_configs.py checks it against the installed rl_zoo3 of that version): its
# MuJoCo entries are one block, the CrossQ paper's settings (Bhatt et al., ICLR 2024): learning rate 1e-3, the actor
# updated every 3 critic steps, 5,000 steps before the first update, a 256 x 256 actor and 2048 x 2048 critics with
# batch renormalisation and no target network (SBX's CrossQ defaults). rl_zoo3's n_timesteps (5M) is its budget; the
# benchmark trains --timesteps 100000. rl_zoo3 has no v5 entries: each v5 id reuses the v4 entry, as our other files do.
# Pendulum-v1 only of the small tasks: CrossQ takes Box actions. Needs the jax extra (SBX, JAX). Not an sb3-hopper
# algorithm: no entropy target of the report's, no target critics.
# Zoo format (rl_zoo3).
Hopper-v4: &mujoco
  buffer_size: 1_000_000
  learning_rate: !!float 1e-3
  learning_starts: 5000
  n_timesteps: !!float 5e6
  policy: 'MlpPolicy'
  policy_delay: 3
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], qf=[2048, 2048]))"

Hopper-v5: *mujoco
Walker2d-v4: *mujoco
Walker2d-v5: *mujoco
HalfCheetah-v4: *mujoco
HalfCheetah-v5: *mujoco
Ant-v4: *mujoco
Ant-v5: *mujoco

# A small task, for a first run (`sb3-hopper train crossq_zoo --env Pendulum-v1`): rl_zoo3's entry, its own budget
Pendulum-v1:
  n_timesteps: 20000
  policy: 'MlpPolicy'
  policy_delay: 2
  policy_kwargs: "dict(net_arch=[256, 256])"
