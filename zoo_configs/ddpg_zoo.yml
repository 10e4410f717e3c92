# SB3's DDPG with rl_zoo3's own hyperparameters, run under the report's protocol beside SB3's A2C, PPO and TD3
# (`sb3-hopper reproduce --extra-rows`). Each v4 entry and the Pendulum-v1 entry is a verbatim copy of the entry of
# the same id in rl_zoo3 2.9.2's hyperparams/ddpg.yml (tests/test_configs.py checks it against the installed rl_zoo3
# of that version): its MuJoCo entries are one block, DDPG's defaults (learning rate 1e-3, batch 256, 400 x 300
# networks, one gradient step a step) with 10,000 steps before the first update and Gaussian exploration noise of
# std 0.1 (noise_type / noise_std, rl_zoo3's keys: SB3's DDPG has no action noise by default). rl_zoo3 has no v5
# entries: each v5 id reuses the v4 entry, as our other files do. Pendulum-v1 only of the small tasks: DDPG takes Box
# actions, not CartPole-v1's Discrete ones. Not an sb3-hopper algorithm: a deterministic actor, one critic.
# Zoo format (rl_zoo3).
Hopper-v4: &mujoco
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  learning_starts: 10000
  noise_type: 'normal'
  noise_std: 0.1
  train_freq: 1
  gradient_steps: 1
  learning_rate: !!float 1e-3
  batch_size: 256
  policy_kwargs: "dict(net_arch=[400, 300])"

Hopper-v5: *mujoco
Walker2d-v4: *mujoco
Walker2d-v5: *mujoco
HalfCheetah-v4: *mujoco
HalfCheetah-v5: *mujoco
Ant-v4: *mujoco
Ant-v5: *mujoco

# A small task, for a first run (`sb3-hopper train ddpg_zoo --env Pendulum-v1`): rl_zoo3's entry, its own budget
# (20000 steps, the first 10,000 before any update).
Pendulum-v1:
  n_timesteps: 20000
  policy: 'MlpPolicy'
  gamma: 0.98
  buffer_size: 200000
  learning_starts: 10000
  noise_type: 'normal'
  noise_std: 0.1
  gradient_steps: 1
  train_freq: 1
  learning_rate: !!float 1e-3
  policy_kwargs: "dict(net_arch=[400, 300])"
