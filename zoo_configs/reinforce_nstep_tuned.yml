# Reinforce's class on 32-step windows, tuned for Hopper (sb3-hopper's own settings, not the report's). Not
# REINFORCE: a return cut at the window's end and bootstrapped with V there is an n-step actor-critic, so
# this entry is labelled as one and is not compared with REINFORCE's numbers. It was `reinforce_tuned`
# until REINFORCE got its own tuned entry on complete episodes (reinforce_tuned.yml); its results folders
# were renamed with it. Each key below differs from the report's settings, with the reason. Evidence:
# docs/results/tuning.md (tuned vs report over 5 seeds; the key-by-key ablation was run for
# gae_reinforce_tuned, whose changes these share). Tuned on Hopper-v4 only; Hopper-v5 reuses the entry.
# Zoo format (rl_zoo3).
Hopper-v4: &tuned
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  # 8 envs x 32 steps an update instead of one episode: 256 transitions, about 390 updates in 100k
  # steps. The return is Monte-Carlo up to the cut and bootstrapped with V there (early Hopper episodes
  # are 20-100 steps long, so most returns in a rollout end with their episode).
  n_envs: 8
  n_steps: 32
  # Running mean/std of observations and of discounted returns (VecNormalize).
  normalize: true
  # Advantages G - V standardised in each batch: the step size stops depending on the return's scale.
  normalize_advantage: true
  # Gradient norm clipped to 0.5 (as SB3's A2C/PPO).
  max_grad_norm: 0.5
  # Actor learning rate 1e-3 (report: 3e-4): advantages are standardised, so a larger step stays stable.
  learning_rate: !!float 1e-3
  critic_learning_rate: !!float 1e-3
  # 20 critic steps an update (report: 80): fewer steps on a smaller batch.
  n_critic_updates: 20
  gamma: 0.99

Hopper-v5: *tuned

# Small tasks, for a first run in seconds (`sb3-hopper train reinforce_nstep_tuned --env Pendulum-v1`): Hopper's
# entry, untuned there, with a budget of the task's. Pendulum-v1 (Box actions): 100k steps, about 390 updates.
Pendulum-v1:
  <<: *tuned
  n_timesteps: 100000
# CartPole-v1 (Discrete actions): 30k steps.
CartPole-v1:
  <<: *tuned
  n_timesteps: 30000
