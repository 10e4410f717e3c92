algo: sac_fixed
env: Hopper-v4
seed: 1
n_timesteps: 500000
config: null
vec_env: dummy
sac_backend: sbx
hyperparams:
  n_timesteps: 500000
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
  ent_coef: 0.3
  policy_kwargs: dict(net_arch=[256, 256])
resolved:
  learning_rate: 0.0003
  buffer_size: 1000000
  start_steps: 1000
  learning_starts: 500
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq:
  - 50
  - '<TrainFrequencyUnit.STEP: ''step''>'
  gradient_steps: 50
  ent_coef: "ConstantEntropyCoef(\n    # attributes\n    ent_coef_init = 0.3\n)"
  target_entropy: np.float32(-3.0)
  policy_kwargs:
    net_arch:
    - 256
    - 256
    use_sde: false
  weight_init: flax
  qf_learning_rate: 0.0003
  policy_delay: 1
  action_noise: null
  replay_buffer_class: <class 'stable_baselines3.common.buffers.ReplayBuffer'>
  replay_buffer_kwargs: {}
  n_steps: 1
  use_sde: false
  sde_sample_freq: -1
  use_sde_at_warmup: false
  tensorboard_log: null
  param_resets: null
  verbose: 0
  seed: 1
  device: device(type='cpu')
