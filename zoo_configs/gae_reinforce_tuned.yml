# GAEReinforce, tuned for Hopper (sb3-hopper's own settings, not the report's): the report's entry is
# gae_reinforce.yml. Each key below differs from the report's settings, with the reason; the evidence
# (a leave-one-out ablation over 3 seeds at 100k steps) is docs/results/tuning.md.
# Tuned on Hopper-v4 only; Hopper-v5 reuses the entry. Zoo format (rl_zoo3); exponents need !!float.
Hopper-v4: &tuned
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  # 8 envs x 8 steps (64 transitions an update, bootstrapped with V at the cut) instead of one episode an
  # update: about 1,500 actor updates in 100k steps instead of a few hundred of very unequal sizes.
  n_envs: 8
  n_steps: 8
  # Running mean/std of observations and of discounted returns (VecNormalize): Hopper's velocities and
  # rewards are on very different scales; the statistics are saved with the best weights.
  normalize: true
  # Advantages standardised in each batch: the step size stops depending on the return's scale.
  normalize_advantage: true
  # Gradient norm clipped to 0.5 (as SB3's A2C/PPO): guards against the rare huge step of a small batch.
  max_grad_norm: 0.5
  # The critic fits the lambda-return A + V (SB3's A2C/PPO) instead of the Monte-Carlo return, which the
  # short, bootstrapped rollouts make noisy.
  critic_target: 'lambda_return'
  # Actor learning rate 1e-3 (report: 3e-4): advantages are standardised, so a larger step stays stable.
  learning_rate: !!float 1e-3
  critic_learning_rate: !!float 1e-3
  # 20 critic steps an update (report: 80 a whole episode): the batch is 64 transitions, and 80 steps on
  # it overfit the critic to the batch.
  n_critic_updates: 20
  gamma: 0.99
  gae_lambda: 0.95

Hopper-v5: *tuned
