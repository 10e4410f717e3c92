algo: one_step_ac_tuned
env: Hopper-v4
seed: 2
n_timesteps: 1000000
config: null
vec_env: dummy
sac_backend: sb3
hyperparams:
  n_timesteps: 1000000
  policy: MlpPolicy
  online: false
  normalize: dict(norm_obs=True, norm_reward=False)
  normalize_advantage: true
  max_grad_norm: 0.5
  learning_rate: lin_1e-3
  critic_learning_rate: lin_1e-3
  n_critic_updates: 10
  gamma: 0.99
  policy_kwargs: dict(squash_mean=True)
  ema_decay: 0.99
resolved:
  learning_rate: LinearSchedule(0.001)
  critic_learning_rate: LinearSchedule(0.001)
  online: false
  gamma: 0.99
  n_critic_updates: 10
  ent_coef: 0.0
  max_grad_norm: 0.5
  normalize_advantage: true
  discounted_policy_gradient: false
  handle_timeout_termination: true
  desired_kl: null
  ema_decay: 0.99
  tau: null
  rollout_buffer_class: null
  rollout_buffer_kwargs: {}
  tensorboard_log: null
  policy_kwargs:
    squash_mean: true
  verbose: 0
  seed: 2
  device: device(type='cpu')
