# Pendulum-v1 for the tests of bad inputs: the packaged configs have MuJoCo entries only
Pendulum-v1:
  n_timesteps: 200
  policy: 'MlpPolicy'
