# GAEReinforce, tuned for Hopper (sb3-hopper's own settings, not the report's): the report's entry is
# gae_reinforce.yml. Each key below differs from the report's settings, with the reason and what undoing
# it alone did in the leave-one-out ablation (normalized AUC at 100k steps, 3 seeds, tuned: 761 ± 272;
# docs/results/tuning.md), made on the entry before its 1M-step stability screen. The screen
# (docs/results/stability.md, variant fix14) then changed the rollout, the policy (squashed mean, initial
# std 1) and the learning rates (decayed), so that a 1M-step run keeps what it learns: final (mean of the
# last 3 evaluations) 735 ± 99 with the 8 x 8 entry (3 seeds), 2434 ± 863 with this one (5 seeds).
# Tuned on Hopper-v4 only; Hopper-v5 reuses the entry.
# Zoo format (rl_zoo3).
Hopper-v4: &tuned
  # The budget the entry is tuned for: 1M steps (the stability screen's). The decayed learning rates and the
  # larger rollout trade early learning for a policy that keeps: at 100k steps (docs/results/tuned_100k) it
  # scores 680 ± 89 (normalized AUC 401 ± 53), where the entry before the screen (commit 14f5973) scored
  # 1989 ± 843 (AUC 719 ± 155).
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  # 8 envs x 32 steps (256 transitions an update, bootstrapped with V at the cut) instead of one episode an
  # update: about 390 actor updates in 100k steps, of equal size. The ablation's 8 x 8 (one episode an
  # update: -123 at 100k) drifts at 1M; 8 x 32 doubles its final score there (stability screen fix1).
  n_envs: 8
  n_steps: 32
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
  # Actor learning rate 1e-3 (report: 3e-4; 3e-4: -302 in the ablation), decayed linearly to 0 over the
  # run (rl_zoo3's lin_ schedule), as the critic's: the last updates are the smallest, so a long run ends
  # on the policy it has found instead of drifting from it (fix14 against fix12, the same without decay:
  # final 2391 against 2072 on seeds 0-2).
  learning_rate: lin_1e-3
  critic_learning_rate: lin_1e-3
  # 20 critic steps an update (report: 80 on a whole episode); the batch is 64 transitions. 80: -138,
  # and slower.
  n_critic_updates: 20
  gamma: 0.99
  gae_lambda: 0.95
  # The Gaussian's mean squashed into the action bounds (tanh): without it most action means drift out
  # of the bounds at 1M steps, where the env clips them and the gradient keeps pushing (stability
  # screen fix4). Initial std 1, as the report's (log_std_init=0): the ablation's exp(-0.5) = 0.61
  # scored higher at 100k (performance 2662 ± 131) but a 1M run with it keeps less (fix12 against fix5,
  # std 1 against 0.61: final 2072 against 1345).
  policy_kwargs: "dict(log_std_init=0.0, squash_mean=True)"

Hopper-v5: *tuned

# The other tasks (issue 27): Hopper's entry, the start of each task's screen (docs/results/screen_1m, made by
# bench/ablation.py --screen task; its README has the command), with the one change the screens adopted, the same
# on the three tasks: the other keys are Hopper's, unscreened there. The v5 ids reuse the v4 entries.
Walker2d-v4: &tasks
  <<: *tuned
  # Initial std exp(-1) = 0.37 (Hopper's: 1). With std 1 the std stays near 0.7-0.9 to the end of a 1M run, the
  # action means near the bounds, and the deterministic policy that is evaluated is far from the sampled one that
  # is trained. Seed 0 at 1M, best weights (final): Walker2d-v4 2880 (1381) against Hopper's entry's 2732 (733),
  # HalfCheetah-v4 5302 (4051) against 1073 (1064), Ant-v4 4612 (4497) against 1089 (159: the standing start, the
  # ant then falls). exp(-2) = 0.14 keeps what it learns but learns less (Walker2d-v4 1368, HalfCheetah-v4 4067).
  policy_kwargs: "dict(log_std_init=-1.0, squash_mean=True)"
Walker2d-v5: *tasks
HalfCheetah-v4: *tasks
HalfCheetah-v5: *tasks
Ant-v4: *tasks
Ant-v5: *tasks

# Small tasks, for a first run in seconds (`sb3-hopper train gae_reinforce_tuned --env Pendulum-v1`): Hopper's entry,
# untuned there, with a budget of the task's (the learning rates decay to 0 over it). Pendulum-v1 (Box actions, bounds
# +-2): 100k steps, about 390 updates.
Pendulum-v1:
  <<: *tuned
  n_timesteps: 100000
# CartPole-v1 (Discrete actions): 30k steps; Hopper's keys but its policy_kwargs, whose squashed Gaussian mean a
# Discrete action space has no use for (squash_mean refuses it; log_std_init is the Gaussian's).
CartPole-v1:
  n_timesteps: 30000
  policy: 'MlpPolicy'
  n_envs: 8
  n_steps: 32
  normalize: true
  normalize_advantage: true
  max_grad_norm: 0.5
  critic_target: 'lambda_return'
  learning_rate: lin_1e-3
  critic_learning_rate: lin_1e-3
  n_critic_updates: 20
  gamma: 0.99
  gae_lambda: 0.95
