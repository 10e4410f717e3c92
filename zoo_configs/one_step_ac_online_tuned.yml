# OneStepActorCritic online (an update after every env.step), tuned for Hopper (sb3-hopper's own
# settings, not the report's): the report's entry is one_step_ac_online.yml. Each key below differs
# from the report's settings, with the reason. Evidence: docs/results/tuning.md (tuned vs report over
# 5 seeds; the key-by-key ablation was run for gae_reinforce_tuned, whose changes these share). Tuned
# on Hopper-v4 only; Hopper-v5 reuses the entry. Zoo format (rl_zoo3).
Hopper-v4: &tuned
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  online: true
  # 16 envs: still one update per env.step, on the batch of their 16 transitions instead of one, which
  # decorrelates consecutive updates (one env: each update sees the next state of the last one).
  n_envs: 16
  # Running mean/std of observations and of discounted returns (VecNormalize).
  normalize: true
  # Gradient norm clipped to 0.5 (as SB3's A2C/PPO).
  max_grad_norm: 0.5
  learning_rate: !!float 3e-4
  critic_learning_rate: !!float 1e-3
  gamma: 0.99

Hopper-v5: *tuned

# Small tasks, for a first run in seconds (`sb3-hopper train one_step_ac_online_tuned --env Pendulum-v1`): Hopper's
# entry, untuned there, with a budget of the task's. Pendulum-v1 (Box actions): 100k steps, 6250 updates of 16.
Pendulum-v1:
  <<: *tuned
  n_timesteps: 100000
# CartPole-v1 (Discrete actions): 50k steps.
CartPole-v1:
  <<: *tuned
  n_timesteps: 50000
