"""The ``sb3-hopper train`` command."""

import json

import pytest

from sb3_hopper import Reinforce
from sb3_hopper.cli import main


def test_train_saves_the_model_and_prints_the_evaluation(tmp_path, capsys):
    args = ["--env", "CartPole-v1", "--timesteps", "300", "--eval-episodes", "2", "--log-dir", str(tmp_path)]
    assert main(["train", "reinforce", *args]) == 0
    run_dir = tmp_path / "reinforce_CartPole-v1_seed0"
    result = json.loads((run_dir / "result.json").read_text())
    assert result["timesteps"] >= 300 and result["eval_episodes"] == 2
    assert f"{result['mean_reward']:.1f} +/- {result['std_reward']:.1f}" in capsys.readouterr().out
    assert Reinforce.load(run_dir / "model.zip").num_timesteps == result["timesteps"]


def test_several_envs_in_episode_mode_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as error:
        main(["train", "reinforce", "--env", "CartPole-v1", "--n-envs", "2", "--log-dir", str(tmp_path)])
    assert error.value.code == 2
    assert "n_envs=2" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_unknown_algorithm(capsys):
    with pytest.raises(SystemExit):
        main(["train", "ppo"])
    assert "invalid choice: 'ppo'" in capsys.readouterr().err
