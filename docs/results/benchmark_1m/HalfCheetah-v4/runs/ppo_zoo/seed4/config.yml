algo: ppo_zoo
env: HalfCheetah-v4
seed: 4
n_timesteps: 1000000
config: null
vec_env: dummy
sac_backend: sb3
hyperparams:
  normalize: true
  n_envs: 1
  policy: MlpPolicy
  n_timesteps: 1000000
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
  policy_kwargs: dict( log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU, net_arch=dict(pi=[256,
    256], vf=[256, 256]) )
resolved:
  learning_rate: 2.0633e-05
  n_steps: 512
  batch_size: 64
  n_epochs: 20
  gamma: 0.98
  gae_lambda: 0.92
  clip_range: FloatSchedule(ConstantSchedule(val=0.1))
  clip_range_vf: null
  normalize_advantage: true
  ent_coef: 0.000401762
  vf_coef: 0.58096
  max_grad_norm: 0.8
  use_sde: false
  sde_sample_freq: -1
  rollout_buffer_class: <class 'stable_baselines3.common.buffers.RolloutBuffer'>
  rollout_buffer_kwargs: {}
  target_kl: null
  tensorboard_log: null
  policy_kwargs:
    log_std_init: -2
    ortho_init: false
    activation_fn: <class 'torch.nn.modules.activation.ReLU'>
    net_arch:
      pi:
      - 256
      - 256
      vf:
      - 256
      - 256
  verbose: 0
  seed: 4
  device: device(type='cpu')
