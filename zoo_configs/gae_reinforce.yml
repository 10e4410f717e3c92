# GAEReinforce: REINFORCE with a learned baseline and GAE(lambda), the report's "REINFORCE with GAE".
Hopper-v4: &hopper-report
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  critic_learning_rate: !!float 1e-3
  gamma: 0.99
  gae_lambda: 0.95
  n_critic_updates: 80

Hopper-v5: *hopper-report
