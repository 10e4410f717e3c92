# OneStepActorCritic, offline: one update at the end of each episode (the report's better variant).
# Zoo format (rl_zoo3): one entry per env id. Numbers with an exponent need !!float (plain YAML reads 1e5 as a string).
# The Hopper entries are the report's settings (its appendix) and equal the class defaults; the other
# MuJoCo entries reuse them untuned.
Hopper-v4: &report
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  critic_learning_rate: !!float 1e-3
  gamma: 0.99
  online: false

Hopper-v5: *report
# The other tasks: Hopper's settings, untuned for that task (the report ran Hopper only).
HalfCheetah-v4: *report
HalfCheetah-v5: *report
Walker2d-v4: *report
Walker2d-v5: *report
Ant-v4: *report
Ant-v5: *report
