# ReportSAC (or ReportSBXSAC with --sac-backend sbx), tuned for Hopper at 100k steps (sb3-hopper's own
# settings, not the report's): the report's entries are sac_auto.yml and sac_fixed.yml. Still SAC: soft
# Q-learning, a squashed Gaussian actor, twin critics with Polyak-averaged targets, the report's 256 x 256
# networks; what changes is the update schedule, its step sizes and the networks' initialisation.
# The candidate is Tianshou's SAC for MuJoCo (examples/mujoco/mujoco_sac.py: actor and critic learning rates
# 1e-3, batch 256, 10,000 random steps first, one update per env step, fixed alpha 0.2), the best public SAC at
# 100k on Hopper (final 2614, normalized AUC 1009). Each key is then undone alone in the leave-one-out screen
# (bench/ablation.py sac_tuned, under the report's dense protocol; docs/results/ablation_sac_100k):
#   python bench/ablation.py sac_tuned --sac-backend sbx --timesteps 100000 --eval-freq 1000 \
#       --eval-episodes 20 --final-episodes 50 --workers 2 --out docs/results/ablation_sac_100k
# Tuned on Hopper-v4; Hopper-v5 and the other tasks reuse the entry (untuned for them, until a screen there
# shows a change that helps).
# Zoo format (rl_zoo3). Numbers with an exponent need !!float (plain YAML reads 1e5 as a string).
Hopper-v4: &tuned
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  # Tianshou's step size for the actor and the critics (SAC takes one rate for all its optimizers; the report:
  # 3e-4)
  learning_rate: !!float 1e-3
  buffer_size: 1000000
  # 10,000 steps of uniform random actions, and the first update after them, as Tianshou (the report: 1000 random
  # steps, updates from step 500): a buffer that covers more than the first falls before the critics fit it
  start_steps: 10000
  learning_starts: 10000
  # 256 transitions a gradient step (the report: 512), half the FLOPs of an update
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  # One gradient step after every env step (the report: 50 steps every 50 env steps; the same number of steps,
  # but each one on a buffer and a policy of the step before)
  train_freq: 1
  gradient_steps: 1
  # A fixed temperature of 0.2, Tianshou's (the report's rows: auto, and a fixed 0.3)
  ent_coef: 0.2
  policy_kwargs: 'dict(net_arch=[256, 256])'
  # PyTorch's initialisation (nn.Linear: weights and biases uniform in +-1/sqrt(fan_in)) on both engines: SB3's
  # draws it anyway, and on SBX it replaces Flax's lecun_normal weights and zero biases. The screen's try3, 3 seeds:
  # final 2015 +- 959 and normalized AUC 725 +- 323, all 3 kept, against Flax's 1466 +- 225, 652 +- 35, none kept
  weight_init: 'torch'

Hopper-v5: *tuned
# The other tasks of the benchmark (docs/results/benchmark.md, its SAC section): Hopper's entry
HalfCheetah-v4: *tuned
HalfCheetah-v5: *tuned
Walker2d-v4: *tuned
Walker2d-v5: *tuned
Ant-v4: *tuned
Ant-v5: *tuned

# A small task, for a first run in minutes (`sb3-hopper train sac_tuned --env Pendulum-v1`): Hopper's entry, untuned
# there, with a budget of the task's and the report's 1000 random steps (its 10,000 would be twice the budget).
# Pendulum-v1 only: SAC's squashed Gaussian takes Box actions, not CartPole-v1's Discrete ones.
Pendulum-v1:
  <<: *tuned
  n_timesteps: 5000
  start_steps: 1000
  learning_starts: 1000
