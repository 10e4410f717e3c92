algo: sac_tuned
env: Ant-v4
seed: 0
n_timesteps: 100000
config: null
vec_env: dummy
sac_backend: sbx
hyperparams:
  n_timesteps: 100000
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 1000000
  start_steps: 10000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: 0.2
  policy_kwargs: dict(net_arch=[256, 256])
  weight_init: torch
  n_steps: 3
resolved:
  learning_rate: 0.001
  buffer_size: 1000000
  start_steps: 10000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq:
  - 1
  - '<TrainFrequencyUnit.STEP: ''step''>'
  gradient_steps: 1
  ent_coef: "ConstantEntropyCoef(\n    # attributes\n    ent_coef_init = 0.2\n)"
  target_entropy: np.float32(-8.0)
  policy_kwargs:
    net_arch:
    - 256
    - 256
    use_sde: false
  weight_init: torch
  qf_learning_rate: 0.001
  policy_delay: 1
  action_noise: null
  replay_buffer_class: <class 'stable_baselines3.common.buffers.NStepReplayBuffer'>
  replay_buffer_kwargs:
    n_steps: 3
    gamma: 0.99
  n_steps: 3
  use_sde: false
  sde_sample_freq: -1
  use_sde_at_warmup: false
  tensorboard_log: null
  param_resets: null
  verbose: 0
  seed: 0
  device: device(type='cpu')
