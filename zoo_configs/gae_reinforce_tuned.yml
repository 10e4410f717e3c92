# GAEReinforce, tuned for Hopper (sb3-hopper's own settings, not the report's): the report's entry is
# gae_reinforce.yml. Each key below differs from the report's settings, with the reason and what undoing
# it alone did in the leave-one-out ablation (normalized AUC at 100k steps, 3 seeds, tuned: 761 ± 272;
# docs/results/tuning.md). Tuned on Hopper-v4 only; Hopper-v5 reuses the entry. Zoo format (rl_zoo3).
Hopper-v4: &tuned
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  # 8 envs x 8 steps (64 transitions an update, bootstrapped with V at the cut) instead of one episode an
  # update: about 1,500 actor updates in 100k steps, of equal size. One episode an update: -123.
  n_envs: 8
  n_steps: 8
  # Running mean/std of observations and of discounted returns (VecNormalize): Hopper's positions,
  # velocities and rewards are on very different scales; the statistics are saved with the best
  # weights. The largest single change: without it, -521.
  normalize: true
  # Advantages standardised in each batch, so the step size does not follow the return's scale. No
  # measurable effect at 100k (+14 without, within the seed spread); kept for the long runs.
  normalize_advantage: true
  # Gradient norm clipped to 0.5 (as SB3's A2C/PPO), against the rare huge step of a small batch. Not
  # supported at 100k (+115 without, within the seed spread of ±230-270); kept for the long runs, a
  # candidate for removal.
  max_grad_norm: 0.5
  # The critic fits the lambda-return A + V (SB3's A2C/PPO) instead of the Monte-Carlo return, which
  # 8-step bootstrapped rollouts make a noisier target. Monte-Carlo target: -192.
  critic_target: 'lambda_return'
  # Actor learning rate 1e-3 (report: 3e-4). 3e-4: -302.
  learning_rate: !!float 1e-3
  critic_learning_rate: !!float 1e-3
  # 20 critic steps an update (report: 80 on a whole episode); the batch is 64 transitions. 80: -138,
  # and slower.
  n_critic_updates: 20
  gamma: 0.99
  gae_lambda: 0.95
  # Initial std exp(-0.5) = 0.61 (report: exp(0) = 1), the std head's bias; adopted after the ablation,
  # where it was the one change tried on top that helped: performance 2662 ± 131 (tuned: 1376 ± 737),
  # normalized AUC +36.
  policy_kwargs: "dict(log_std_init=-0.5)"

Hopper-v5: *tuned
