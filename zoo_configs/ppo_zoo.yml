# SB3's PPO with rl_zoo3's own hyperparameters: the same-protocol anchor of the benchmark beyond Hopper
# (docs/results/benchmark.md). Each v4 entry is a verbatim copy of the entry of the same id in rl_zoo3 2.9.2's
# hyperparams/ppo.yml (tests/test_configs.py checks it against the installed rl_zoo3 of that version), copied so
# that the anchor stays the one that was run when rl_zoo3 changes. rl_zoo3 tuned Hopper-v4, Walker2d-v4 and
# HalfCheetah-v4 (its "Tuned" block); its Ant-v4 entry is its MuJoCo defaults: VecNormalize and SB3's PPO
# defaults (its tuned Ant-v4 entry is commented out there). rl_zoo3 has no v5 entries: each v5 id reuses the v4
# entry, as our other files do. Not an sb3-hopper algorithm: PPO's clipped objective, several epochs of
# minibatches an update, one network optimizer.
# Zoo format (rl_zoo3).
Hopper-v4: &hopper
  normalize: true
  n_envs: 1
  policy: 'MlpPolicy'
  n_timesteps: !!float 1e6
  batch_size: 32
  n_steps: 512
  gamma: 0.999
  learning_rate: 9.80828e-05
  ent_coef: 0.00229519
  clip_range: 0.2
  n_epochs: 5
  gae_lambda: 0.99
  max_grad_norm: 0.7
  vf_coef: 0.835671
  policy_kwargs: "dict(
                    log_std_init=-2,
                    ortho_init=False,
                    activation_fn=nn.ReLU,
                    net_arch=dict(pi=[256, 256], vf=[256, 256])
                  )"

Hopper-v5: *hopper

Walker2d-v4: &walker2d
  normalize: true
  n_envs: 1
  policy: 'MlpPolicy'
  n_timesteps: !!float 1e6
  batch_size: 32
  n_steps: 512
  gamma: 0.99
  learning_rate: 5.05041e-05
  ent_coef: 0.000585045
  clip_range: 0.1
  n_epochs: 20
  gae_lambda: 0.95
  max_grad_norm: 1
  vf_coef: 0.871923

Walker2d-v5: *walker2d

HalfCheetah-v4: &halfcheetah
  normalize: true
  n_envs: 1
  policy: 'MlpPolicy'
  n_timesteps: !!float 1e6
  batch_size: 64
  n_steps: 512
  gamma: 0.98
  learning_rate: 2.0633e-05
  ent_coef: 0.000401762
  clip_range: 0.1
  n_epochs: 20
  gae_lambda: 0.92
  max_grad_norm: 0.8
  vf_coef: 0.58096
  policy_kwargs: "dict(
                    log_std_init=-2,
                    ortho_init=False,
                    activation_fn=nn.ReLU,
                    net_arch=dict(pi=[256, 256], vf=[256, 256])
                  )"

HalfCheetah-v5: *halfcheetah

Ant-v4: &ant
  normalize: true
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Ant-v5: *ant

# A small task, for a first run (`sb3-hopper train ppo_zoo --env Pendulum-v1`): rl_zoo3 2.9.2's Pendulum-v1 entry,
# verbatim as the ones above (its own budget, 1e5 steps). No CartPole-v1: rl_zoo3's entry there schedules clip_range
# (lin_0.2), and our loader reads a schedule for the learning rates only.
Pendulum-v1:
  n_envs: 4
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_steps: 1024
  gae_lambda: 0.95
  gamma: 0.9
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 1e-3
  clip_range: 0.2
  use_sde: True
  sde_sample_freq: 4
