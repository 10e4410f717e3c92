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

# The other tasks (issue 27): Hopper's entry, the start of each task's screen (docs/results/screen_1m, made by
# bench/ablation.py --screen task; its README has the command), with the one change the screens adopted, the same
# on the three tasks and the same as the GAE entry's: the other keys are Hopper's, unscreened there. Still
# REINFORCE: complete episodes of one env. The v5 ids reuse the v4 entries.
Walker2d-v4: &tasks
  <<: *tuned
  # Initial std exp(-1) = 0.37 (Hopper's entry: the class's default, 1). Seed 0 at 1M, best weights (final):
  # Walker2d-v4 3252 (1622) against Hopper's entry's 660 (584), HalfCheetah-v4 2641 (2405) against 844 (778),
  # Ant-v4 1580 (1105; Hopper's entry not run there: the GAE entry's std 1 stood, then fell).
  policy_kwargs: "dict(log_std_init=-1.0)"
Walker2d-v5: *tasks
HalfCheetah-v4: *tasks
HalfCheetah-v5: *tasks
Ant-v4: *tasks
Ant-v5: *tasks

# Small tasks, for a first run in seconds (`sb3-hopper train reinforce_tuned --env Pendulum-v1`): Hopper's entry,
# untuned there, with a budget of the task's. Pendulum-v1 (Box actions): 50k steps, 250 episodes in updates of 4.
Pendulum-v1:
  <<: *tuned
  n_timesteps: 50000
# CartPole-v1 (Discrete actions): 30k steps.
CartPole-v1:
  <<: *tuned
  n_timesteps: 30000
