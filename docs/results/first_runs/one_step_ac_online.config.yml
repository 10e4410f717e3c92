algo: one_step_ac_online
env: Hopper-v4
seed: 0
n_timesteps: 100000
config: null
hyperparams:
  n_timesteps: 100000
  policy: MlpPolicy
  learning_rate: 0.0003
  critic_learning_rate: 0.001
  gamma: 0.99
  online: true
