# OneStepActorCritic, online: an update after every step.
# Zoo format (rl_zoo3): one entry per env id. Numbers with an exponent need !!float (plain YAML reads 1e5 as a string).
# The Hopper entries are the report's settings (its appendix) and equal the class defaults; the other
# MuJoCo entries reuse them untuned.
Hopper-v4: &report
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  critic_learning_rate: !!float 1e-3
  gamma: 0.99
  online: true

Hopper-v5: *report
# The other tasks: Hopper's settings, untuned for that task (the report ran Hopper only).
HalfCheetah-v4: *report
HalfCheetah-v5: *report
Walker2d-v4: *report
Walker2d-v5: *report
Ant-v4: *report
Ant-v5: *report

# Small tasks, for a first run in seconds (`sb3-hopper train one_step_ac_online --env Pendulum-v1`): the report's
# settings, untuned there, with a budget of the task's (an update after every step costs more time a step than the
# episode-mode entries). No normalize, as the report's entry.
# Pendulum-v1 (Box actions): 30k steps; little is learned there (an untrained policy scores about -1100 to -1300).
Pendulum-v1:
  <<: *report
  n_timesteps: 30000
# CartPole-v1 (Discrete actions): 10k steps, as an update after each step of Discrete actions runs in torch (the
# NumPy update is for Box actions): 300-750 steps a second on one core. The deterministic policy of an untrained network
# keeps the pole up about 330 steps (over 50 episodes, seed 0); this entry's weights of 10k steps 424.
CartPole-v1:
  <<: *report
  n_timesteps: 10000
