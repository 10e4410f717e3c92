"""rl_zoo3 integration: same constructor arguments as our loader, train, enjoy, optimize (the `zoo` extra)."""

import argparse

import pytest

from sb3_hopper.configs import config_path, load_entry
from sb3_hopper.registry import CONFIG_NAMES as ALGOS
from sb3_hopper.zoo import run_zoo

rl_zoo3 = pytest.importorskip("rl_zoo3")


def zoo_hyperparams(algo, env_id, config):
    from rl_zoo3.exp_manager import ExperimentManager

    from sb3_hopper.zoo import register

    register()
    manager = ExperimentManager(argparse.Namespace(), algo, env_id, "unused", config=str(config))
    hyperparams, _ = manager.read_hyperparameters()
    hyperparams, _, _, _ = manager._preprocess_hyperparams(hyperparams)
    return hyperparams


def assert_same_arguments(ours, theirs):
    assert set(ours) == set(theirs) - {"policy"}
    for key, value in ours.items():
        if callable(theirs[key]) and not isinstance(theirs[key], type):
            # rl_zoo3 wraps constant learning rates in a schedule: compare the values along training
            for progress in (1.0, 0.5, 0.0):
                expected = value(progress) if callable(value) else value
                assert theirs[key](progress) == pytest.approx(expected), key
        else:
            assert theirs[key] == value, key


@pytest.mark.parametrize("algo", ALGOS)
def test_same_entry_gives_the_same_constructor_arguments(algo):
    path = config_path(algo)
    assert_same_arguments(load_entry(algo, "Hopper-v4").hyperparams, zoo_hyperparams(algo, "Hopper-v4", path))


def test_same_arguments_with_schedules_and_policy_kwargs(tmp_path):
    path = tmp_path / "gae.yml"
    path.write_text("""
Hopper-v4:
  n_timesteps: !!float 1e4
  policy: 'MlpPolicy'
  n_envs: 2
  n_steps: 64
  learning_rate: lin_1e-3
  critic_learning_rate: lin_2e-3
  gae_lambda: 0.9
  policy_kwargs: "dict(net_arch=dict(pi=[32, 32], vf=[64]), activation_fn=nn.ReLU, log_std_init=-0.5)"
""")
    ours = load_entry("gae_reinforce", "Hopper-v4", path)
    theirs = zoo_hyperparams("gae_reinforce", "Hopper-v4", path)
    assert_same_arguments(ours.hyperparams, theirs)


def test_zoo_train_enjoy_and_optimize(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    common = ["--env", "Hopper-v4", "--seed", "0", "-f", "logs", "--verbose", "0"]
    assert (
        run_zoo("train", ["--algo", "one_step_ac", *common, "-n", "1500", "--eval-freq", "500", "--eval-episodes", "2"]) == 0
    )
    run = tmp_path / "logs" / "one_step_ac" / "Hopper-v4_1"
    assert (run / "Hopper-v4.zip").is_file() and (run / "best_model.zip").is_file() and (run / "evaluations.npz").is_file()
    assert run_zoo("enjoy", ["--algo", "one_step_ac", "--env", "Hopper-v4", "-f", "logs", "--exp-id", "1", "--no-render",
                             "-n", "200"]) == 0  # fmt: skip
    assert run_zoo("train", ["--algo", "reinforce", *common, "-n", "500", "-optimize", "--n-trials", "2", "--n-jobs", "1",
                             "--sampler", "random", "--pruner", "none", "--n-evaluations", "1", "--eval-episodes", "1",
                             "--no-optim-plots"]) == 0  # fmt: skip
    reports = list((tmp_path / "logs" / "reinforce").glob("report_Hopper-v4_2-trials-500-random-none_*.csv"))
    assert len(reports) == 1 and "params_critic_learning_rate" in reports[0].read_text().splitlines()[0]


def test_auc_eval_callback_as_an_rl_zoo3_callback(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    config = tmp_path / "reinforce.yml"
    config.write_text(f"""
Hopper-v4:
  n_timesteps: 600
  policy: 'MlpPolicy'
  n_critic_updates: 2
  callback:
    - sb3_hopper.callbacks.AUCEvalCallback:
        eval_env: Hopper-v4
        eval_freq: 300
        n_eval_episodes: 1
        log_path: {tmp_path / "auc"}
        verbose: 0
""")
    args = ["--algo", "reinforce", "--env", "Hopper-v4", "--conf-file", str(config), "-f", "logs", "--eval-freq", "-1"]
    assert run_zoo("train", [*args, "--verbose", "0"]) == 0
    rows = (tmp_path / "auc" / "evaluations.csv").read_text().splitlines()
    assert [row.split(",")[0] for row in rows[1:]] == ["300", "600"]
