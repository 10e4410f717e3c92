# Reinforce: REINFORCE with a learned baseline, the report's "REINFORCE without GAE" (its appendix).
# Zoo format; numbers with an exponent need !!float (plain YAML reads 1e5 as a string).
Hopper-v4: &hopper-report
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  critic_learning_rate: !!float 1e-3
  gamma: 0.99
  n_critic_updates: 80

Hopper-v5: *hopper-report
