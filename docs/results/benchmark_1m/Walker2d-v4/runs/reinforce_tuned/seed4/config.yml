algo: reinforce_tuned
env: Walker2d-v4
seed: 4
n_timesteps: 1000000
config: null
vec_env: dummy
sac_backend: sb3
hyperparams:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_episodes: 4
  normalize: true
  normalize_advantage: true
  max_grad_norm: 0.5
  learning_rate: 0.001
  critic_learning_rate: 0.001
  n_critic_updates: 20
  gamma: 0.99
  policy_kwargs: dict(log_std_init=-1.0)
resolved:
  learning_rate: 0.001
  critic_learning_rate: 0.001
  n_steps: null
  n_episodes: 4
  gamma: 0.99
  n_critic_updates: 20
  ent_coef: 0.0
  max_grad_norm: 0.5
  normalize_advantage: true
  discounted_policy_gradient: false
  handle_timeout_termination: true
  tensorboard_log: null
  policy_kwargs:
    log_std_init: -1.0
  verbose: 0
  seed: 4
  device: device(type='cpu')
