algo: one_step_ac_online_tuned
env: Hopper-v4
seed: 0
n_timesteps: 1000000
config: null
vec_env: dummy
sac_backend: sb3
hyperparams:
  n_timesteps: 1000000
  policy: MlpPolicy
  online: true
  n_envs: 64
  normalize: dict(norm_obs=True, norm_reward=False)
  max_grad_norm: 0.5
  learning_rate: lin_3e-4
  critic_learning_rate: lin_1e-3
  gamma: 0.99
  n_critic_updates: 4
  policy_kwargs: dict(squash_mean=True)
resolved:
  learning_rate: LinearSchedule(0.0003)
  critic_learning_rate: LinearSchedule(0.001)
  online: true
  gamma: 0.99
  n_critic_updates: 4
  ent_coef: 0.0
  max_grad_norm: 0.5
  normalize_advantage: false
  discounted_policy_gradient: false
  handle_timeout_termination: true
  desired_kl: null
  ema_decay: null
  tau: null
  rollout_buffer_class: null
  rollout_buffer_kwargs: {}
  tensorboard_log: null
  policy_kwargs:
    squash_mean: true
  verbose: 0
  seed: 0
  device: device(type='cpu')
