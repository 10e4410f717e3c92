# OneStepActorCritic, the report's "offline" variant (one update at the end of each episode).
# The online variant is the same entry with online: true.
Hopper-v4: &hopper-report
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  critic_learning_rate: !!float 1e-3
  gamma: 0.99
  online: false

Hopper-v5: *hopper-report
