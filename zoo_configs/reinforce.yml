# Reinforce: REINFORCE with a learned baseline, the report's "REINFORCE without GAE".
# Zoo format (rl_zoo3): one entry per env id. Numbers with an exponent need !!float (plain YAML reads 1e5 as a string).
# The Hopper entries are the report's settings (its appendix) and equal the class defaults; the other
# MuJoCo entries reuse them untuned.
Hopper-v4: &report
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  critic_learning_rate: !!float 1e-3
  gamma: 0.99
  n_critic_updates: 80

Hopper-v5: *report
# The other tasks: Hopper's settings, untuned for that task (the report ran Hopper only).
HalfCheetah-v4: *report
HalfCheetah-v5: *report
Walker2d-v4: *report
Walker2d-v5: *report
Ant-v4: *report
Ant-v5: *report

# Small tasks, for a first run in seconds (`sb3-hopper train reinforce --env Pendulum-v1`): the report's settings,
# untuned there, with a budget of the task's. No normalize: on Pendulum-v1 VecNormalize scored the same at 50k steps
# (-1244.9 against -1249.1 for the best weights over 50 episodes, seed 0), so the entry stays the report's.
# Pendulum-v1 (Box actions): 50k steps, 250 episodes of 200 steps; little is learned there (an untrained policy
# scores about -1100 to -1300).
Pendulum-v1:
  <<: *report
  n_timesteps: 50000
# CartPole-v1 (Discrete actions): 30k steps. The deterministic policy of an untrained network already keeps the pole
# up about 330 steps (over 50 episodes, seed 0); the best weights of 30k steps 492 (500 is the time limit), of 20k
# steps no more than the untrained policy.
CartPole-v1:
  <<: *report
  n_timesteps: 30000
