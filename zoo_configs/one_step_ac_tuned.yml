# OneStepActorCritic offline (one update at the end of each episode), tuned for Hopper (sb3-hopper's
# own settings, not the report's): the report's entry is one_step_ac.yml. Each key below differs from
# the report's settings, with the reason. Evidence: docs/results/tuning.md (tuned vs report over 5
# seeds; the key-by-key ablation was run for gae_reinforce_tuned, whose changes these share). Tuned on
# Hopper-v4 only; Hopper-v5 reuses the entry. Zoo format (rl_zoo3).
Hopper-v4: &tuned
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  online: false
  # Running mean/std of observations and of discounted returns (VecNormalize).
  normalize: true
  # TD errors standardised over the episode: the step size stops depending on the return's scale.
  normalize_advantage: true
  # Gradient norm clipped to 0.5 (as SB3's A2C/PPO).
  max_grad_norm: 0.5
  # Actor learning rate 1e-3 (report: 3e-4): the TD errors are standardised, so a larger step stays stable.
  learning_rate: !!float 1e-3
  critic_learning_rate: !!float 1e-3
  # 10 critic steps an episode (report: 1): the TD targets of the next episode need a critic that
  # has caught up with the last one.
  n_critic_updates: 10
  gamma: 0.99

Hopper-v5: *tuned

# Small tasks, for a first run in seconds (`sb3-hopper train one_step_ac_tuned --env Pendulum-v1`): Hopper's entry,
# untuned there, with a budget of the task's. Pendulum-v1 (Box actions): 50k steps, 250 episodes (updates).
Pendulum-v1:
  <<: *tuned
  n_timesteps: 50000
# CartPole-v1 (Discrete actions): 20k steps.
CartPole-v1:
  <<: *tuned
  n_timesteps: 20000
