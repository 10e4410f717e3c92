algo: reinforce_tuned
env: Walker2d-v4
seed: 1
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
  learning_rate: lin_1e-3
  critic_learning_rate: lin_1e-3
  n_critic_updates: 20
  gamma: 0.99
  policy_kwargs: dict(log_std_init=-1.0, squash_mean=True)
resolved:
  learning_rate: LinearSchedule(0.001)
  critic_learning_rate: LinearSchedule(0.001)
  n_steps: null
  n_episodes: 4
  gamma: 0.99
  n_critic_updates: 20
  ent_coef: 0.0
  max_grad_norm: 0.5
  normalize_advantage: true
  discounted_policy_gradient: false
  handle_timeout_termination: true
  desired_kl: null
  ema_decay: null
  tau: null
  rollout_buffer_class: null
  rollout_buffer_kwargs: {}
  tensorboard_log: null
  policy_kwargs:
    log_std_init: -1.0
    squash_mean: true
  verbose: 0
  seed: 1
  device: device(type='cpu')
