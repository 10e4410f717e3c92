# ReportSAC with the entropy temperature tuned automatically (the report's "AET").
# Zoo format (rl_zoo3): one entry per env id. Numbers with an exponent need !!float (plain YAML reads 1e5 as a string).
# The Hopper entries are the report's settings (its appendix) and equal the class defaults; the other
# MuJoCo entries reuse them untuned.
Hopper-v4: &report
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  start_steps: 1000
  learning_starts: 500
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 50
  gradient_steps: 50
  ent_coef: 'auto'
  policy_kwargs: 'dict(net_arch=[256, 256])'

Hopper-v5: *report
# The other tasks: Hopper's settings, untuned for that task (the report ran Hopper only).
HalfCheetah-v4: *report
HalfCheetah-v5: *report
Walker2d-v4: *report
Walker2d-v5: *report
Ant-v4: *report
Ant-v5: *report

# A small task, for a first run in minutes (`sb3-hopper train sac_auto --env Pendulum-v1`): the report's settings, untuned
# there, with a budget of the task's. Pendulum-v1 only: SAC's squashed Gaussian takes Box actions, not CartPole-v1's
# Discrete ones. 5000 steps (rl_zoo3's SAC entry: 20000), 1000 of them random, then 50 gradient steps of 512
# transitions every 50 steps, which cost most of the time: 17-40 steps a second on one busy core, minutes in all. The
# policy swings the pendulum up within them (sac_auto, seed 0: -167 +- 92 over 50 episodes; untrained about -1250).
Pendulum-v1:
  <<: *report
  n_timesteps: 5000
