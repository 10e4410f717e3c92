algo: ppo_zoo
env: Ant-v4
seed: 4
n_timesteps: 1000000
config: null
vec_env: dummy
sac_backend: sb3
hyperparams:
  normalize: true
  n_timesteps: 1000000
  policy: MlpPolicy
resolved:
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: FloatSchedule(ConstantSchedule(val=0.2))
  clip_range_vf: null
  normalize_advantage: true
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: false
  sde_sample_freq: -1
  rollout_buffer_class: <class 'stable_baselines3.common.buffers.RolloutBuffer'>
  rollout_buffer_kwargs: {}
  target_kl: null
  tensorboard_log: null
  policy_kwargs: {}
  verbose: 0
  seed: 4
  device: device(type='cpu')
