algo: sac_auto
env: Hopper-v4
seed: 0
n_timesteps: 20000
config: null
hyperparams:
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 1000000
  start_steps: 1000
  learning_starts: 500
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 50
  gradient_steps: 50
  ent_coef: auto
  policy_kwargs: dict(net_arch=[256, 256])
