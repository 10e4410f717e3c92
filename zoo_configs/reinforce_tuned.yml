# Reinforce, tuned for Hopper (sb3-hopper's own settings, not the report's) and still REINFORCE: the
# return of every step is the Monte-Carlo return of its complete episode (episode mode, one env). The
# report's entry is reinforce.yml; the windowed entry that bootstraps at a cut is reinforce_nstep_tuned.yml.
# Each key below differs from the report's settings, with the reason; the changes are those of the
# windowed entry (docs/results/tuning.md), except the rollout unit. Hopper-v5 reuses the entry.
# Zoo format (rl_zoo3).
Hopper-v4: &tuned
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  # 4 complete episodes an update instead of one: a batch of 4 Monte-Carlo returns per update lowers the
  # gradient's variance (one env: a VecEnv resets its envs on its own, so only one env keeps every
  # episode whole). A time-limit truncation still adds gamma * V(terminal observation), as the report's
  # entry does (handle_timeout_termination): the limit is not a termination of the task.
  n_episodes: 4
  # Running mean/std of observations and of discounted returns (VecNormalize).
  normalize: true
  # Advantages G - V standardised in each batch: the step size stops depending on the return's scale.
  normalize_advantage: true
  # Gradient norm clipped to 0.5 (as SB3's A2C/PPO).
  max_grad_norm: 0.5
  # Actor learning rate 1e-3 (report: 3e-4): advantages are standardised, so a larger step stays stable.
  learning_rate: !!float 1e-3
  critic_learning_rate: !!float 1e-3
  # 20 critic steps an update (report: 80).
  n_critic_updates: 20
  gamma: 0.99

Hopper-v5: *tuned

# The other tasks (issue 27): Hopper's entry, the starting point of each task's screen
# (bench/ablation.py --screen task); an entry of a task's own replaces its line once its screen has run.
Walker2d-v4: *tuned
Walker2d-v5: *tuned
HalfCheetah-v4: *tuned
HalfCheetah-v5: *tuned
Ant-v4: *tuned
Ant-v5: *tuned
