# Pendulum-v1 for the tests of bad inputs, a budget of 200 steps (the packaged Pendulum-v1 entries train for longer)
Pendulum-v1:
  n_timesteps: 200
  policy: 'MlpPolicy'
