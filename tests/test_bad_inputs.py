"""A careless or hostile user's inputs: each is refused early in one sentence naming the culprit, never a traceback.

The command line: exit status 2 and one line on stderr; the Python API: a ValueError naming the argument.
"""

import json
import re
import zipfile
from pathlib import Path

import pytest
from stable_baselines3 import PPO

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce, ReportSAC
from sb3_hopper.callbacks import AUCEvalCallback
from sb3_hopper.cli import main

CARTPOLE = "CartPole-v1:\n  n_timesteps: 200\n  policy: 'MlpPolicy'\n"
# An entry for Pendulum (the packaged configs have MuJoCo entries only): every algorithm reads it
PENDULUM_CONFIG = Path(__file__).parent / "pendulum.yml"
TRAIN = ["train", "reinforce", "--env", "Pendulum-v1", "--config", str(PENDULUM_CONFIG), "--timesteps", "200",
         "--eval-freq", "0", "--verbose", "0"]  # fmt: skip


def exit_code(argv):
    try:
        return main(argv)
    except SystemExit as error:  # argparse's own refusals
        return error.code


def config(tmp_path: Path, text: str) -> str:
    path = tmp_path / f"entry{len(list(tmp_path.glob('entry*.yml')))}.yml"
    path.write_text(text)
    return str(path)


# (arguments after TRAIN, or a whole command line when it starts with a subcommand; the message, a regex)
CLI_CASES = {
    "unknown algorithm": (["train", "reinfroce"], r"unknown algorithm 'reinfroce'.*Did you mean 'reinforce'"),
    "no entry for the env": (["train", "reinforce", "--env", "Pendulum-v0"], r"no entry for 'Pendulum-v0'"),
    "unknown hyperparameter": (["-p", "n_critic_update=3"], r"unknown hyperparameter 'n_critic_update'"),
    "gamma out of range": (["-p", "gamma=2"], r"gamma=2 is out of range"),
    "malformed schedule": (["-p", "learning_rate=lin_abc"], r"learning_rate='lin_abc' is a string"),
    "other schedule": (["-p", "learning_rate=cos_1e-3"], r"learning_rate='cos_1e-3'"),
    "unknown policy_kwargs key": (["-p", "policy_kwargs=dict(net_arc=[8])"], r"net_arc"),
    "code in policy_kwargs": (["-p", "policy_kwargs=__import__('os')"], r"is not allowed in"),
    "unknown env_kwargs key": (["-p", "env_kwargs={gravity_x: 1}"], r"gravity_x"),
    "unknown normalize key": (["-p", "normalize=dict(norm_obz=True)"], r"norm_obz"),
    "negative seed": (["--seed", "-1"], r"--seed: expected a seed in 0..2\*\*32-1, got -1"),
    "seed too large": (["--seed", str(2**40)], r"expected a seed in 0\.\.2\*\*32-1"),
    "unknown device": (["--device", "foo"], r"'foo' is not a torch device"),
    "zero timesteps": (["--timesteps", "0"], r"--timesteps: expected an integer >= 1, got 0"),
    "zero envs": (["--n-envs", "0"], r"--n-envs: expected an integer >= 1"),
    "n_steps zero": (["-p", "n_steps=0"], r"n_steps=0 is invalid"),
    "both rollout units": (["-p", "n_steps=8", "n_episodes=2"], r"n_steps=8 and n_episodes=2 are both set"),
    "zero eval episodes": (["--eval-episodes", "0"], r"--eval-episodes: expected an integer >= 1"),
    "zero eval envs": (["--eval-envs", "0"], r"--eval-envs: expected an integer >= 1"),
    "override without =": (["-p", "gamma"], r"expected key=value, got 'gamma'"),
    "envpool threads alone": (["--envpool-threads", "2"], r"--envpool-threads 2 needs --vec-env envpool"),
    "unknown vec env": (["--vec-env", "gpu"], r"invalid choice: 'gpu'"),
    "untrusted callback": (["-p", "callback=envs.InterruptAt"], r"'envs.InterruptAt' is not from a trusted package"),
    "shell command as callback": (["-p", "callback={os.system: {command: 'true'}}"], r"'os.system' is not from a trusted"),
    "callback of the wrong kind": (["-p", "callback=gymnasium.wrappers.TimeLimit"], r"is not a .*BaseCallback subclass"),
    "wrapper of the wrong kind": (["-p", "env_wrapper=stable_baselines3.common.callbacks.EvalCallback"],
                                  r"is not a gymnasium.core.Wrapper subclass"),
    "budget not a number": (["-p", "n_timesteps=abc"], r"n_timesteps='abc' is not a number"),
    "sac gamma": (["train", "sac_auto", *TRAIN[2:6], "-p", "gamma=1.5"], r"gamma=1.5 is out of range"),
    "sac tau": (["train", "sac_auto", *TRAIN[2:6], "-p", "tau=5"], r"tau=5 is out of range"),
    "sac batch size": (["train", "sac_fixed", *TRAIN[2:6], "-p", "batch_size=0"], r"batch_size=0 is invalid"),
    "evaluate nothing": (["evaluate", "no/such/run"], r"no model at 'no/such/run/model.zip'"),
    "evaluate zero episodes": (["evaluate", "x", "--episodes", "0"], r"--episodes: expected an integer >= 1"),
    "table of no folder": (["table", "no/such/folder"], r"no/such/folder holds no runs"),
    "plot of no folder": (["plot", "no/such/folder"], r"no/such/folder holds no runs"),
    "unknown row": (["reproduce", "--rows", "dqn", "--dry-run"], r"unknown rows \['dqn'\]"),
    "negative reproduce seed": (["reproduce", "--seeds", "-3", "--dry-run"], r"--seeds: expected a seed"),
    "zero workers": (["reproduce", "--workers", "0", "--dry-run"], r"--workers: expected an integer >= 1"),
    "unknown sac engine": (["reproduce", "--sac-backend", "tf", "--dry-run"], r"invalid choice: 'tf'"),
    "zero reproduce timesteps": (["reproduce", "--timesteps", "0"], r"--timesteps: expected an integer >= 1"),
    "ray retries": (["reproduce", "--backend", "ray", "--max-retries", "-1", "--rows", "reinforce", "--seeds", "0"],
                    r"max_retries=-1 is invalid"),
}  # fmt: skip


@pytest.mark.parametrize("case", CLI_CASES)
def test_the_command_line_refuses_in_one_sentence(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv, message = CLI_CASES[case]
    if argv[0] not in ("train", "evaluate", "table", "plot", "reproduce"):
        argv = [*TRAIN, *argv]
    if argv[0] == "train":
        argv = [*argv, "--log-dir", str(tmp_path / "logs")]
    if argv[0] == "reproduce" and "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "results")]
    assert exit_code(argv) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert "Traceback" not in err
    assert not (tmp_path / "logs").exists() or not any((tmp_path / "logs").iterdir())  # no half-made run folder


def test_a_config_file_that_is_missing_malformed_or_refers_to_unknown_things(tmp_path, capsys):
    cases = [
        (str(tmp_path / "none.yml"), r"none.yml' does not exist"),
        (config(tmp_path, "CartPole-v1: [unclosed\n"), r"is not valid YAML"),
        (config(tmp_path, "- just\n- a list\n"), r"must map env ids to hyperparameters"),
        (config(tmp_path, "NoSuchEnv-v9:\n  n_timesteps: 100\n"), r"NoSuchEnv"),
        (config(tmp_path, CARTPOLE + "  n_envs: 0\n"), r"n_envs=0 is invalid"),
    ]
    for path, message in cases:
        env = "NoSuchEnv-v9" if "NoSuchEnv" in message else "CartPole-v1"
        assert exit_code(["train", "reinforce", "--env", env, "--config", path, "--log-dir", str(tmp_path / "l")]) == 2
        err = capsys.readouterr().err
        assert re.search(message, err) and "Traceback" not in err, (message, err)


def test_sac_on_discrete_actions_is_a_sentence(tmp_path, capsys):
    path = config(tmp_path, CARTPOLE)
    assert exit_code(["train", "sac_auto", "--env", "CartPole-v1", "--config", path, "--log-dir", str(tmp_path)]) == 2
    assert "action space Discrete(2) is not supported by ReportSAC: accepted is a Box" in capsys.readouterr().err


def test_a_log_dir_that_is_a_file(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert exit_code([*TRAIN, "--log-dir", str(tmp_path / "file")]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "file") in err and "Traceback" not in err


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    logs = tmp_path_factory.mktemp("logs")
    assert main([*TRAIN, "--log-dir", str(logs)]) == 0
    return logs / "reinforce_Pendulum-v1_seed0"


def test_evaluate_refuses_truncated_foreign_and_mismatched_models(trained, tmp_path, capsys):
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(trained, broken)
    (broken / "model.zip").write_bytes((trained / "model.zip").read_bytes()[:100])  # truncated
    assert exit_code(["evaluate", str(broken)]) == 2
    assert re.search(r"model.zip' is not a Reinforce model of this run", capsys.readouterr().err)

    PPO("MlpPolicy", "Pendulum-v1").save(broken / "model.zip")  # another library's model
    assert exit_code(["evaluate", str(broken)]) == 2
    assert re.search(r"is not a Reinforce model of this run|does not fit its run's env", capsys.readouterr().err)

    Reinforce("MlpPolicy", "CartPole-v1").save(broken / "model.zip")  # our class, other spaces
    assert exit_code(["evaluate", str(broken)]) == 2
    assert "does not fit its run's env Pendulum-v1" in capsys.readouterr().err

    (broken / "config.yml").write_text("algo: reinforce\n")  # a config.yml without its keys
    assert exit_code(["evaluate", str(broken)]) == 2
    assert "is not the config.yml of a run (KeyError" in capsys.readouterr().err
    with zipfile.ZipFile(tmp_path / "empty.zip", "w"):
        pass
    assert exit_code(["evaluate", str(tmp_path / "empty.zip")]) == 2
    assert "config.yml' is missing" in capsys.readouterr().err


def test_a_failure_during_training_is_one_line_with_the_traceback_in_the_run_folder(tmp_path, capsys):
    # A NaN reward makes a loss non-finite: exit 1, one line, the traceback written beside the saved model
    path = config(tmp_path, "Pendulum-v1:\n  n_timesteps: 400\n  env_wrapper: sb3_hopper_test_nan.NaNReward\n")
    (tmp_path / "sb3_hopper_test_nan.py").write_text(
        "import gymnasium as gym\n\nclass NaNReward(gym.RewardWrapper):\n    def reward(self, reward):\n"
        "        return float('nan')\n"
    )
    import sys

    sys.path.insert(0, str(tmp_path))
    try:
        argv = ["train", "reinforce", "--env", "Pendulum-v1", "--config", path, "--trust", "sb3_hopper_test_nan",
                "--eval-freq", "0", "--verbose", "0", "--log-dir", str(tmp_path / "logs")]  # fmt: skip
        assert exit_code(argv) == 1
    finally:
        sys.path.remove(str(tmp_path))
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "NonFiniteLossError" in err and "Traceback" not in err
    run = tmp_path / "logs" / "reinforce_Pendulum-v1_seed0"
    assert f"full traceback: {run / 'error.txt'}" in err and "Traceback" in (run / "error.txt").read_text()
    assert (run / "model.zip").is_file() and "the model trained so far is in" in err


def test_debug_shows_the_traceback(tmp_path):
    with pytest.raises(ValueError, match="gamma=2 is out of range"):
        main(["--debug", *TRAIN, "-p", "gamma=2", "--log-dir", str(tmp_path)])


def test_table_names_a_truncated_result_and_counts_the_others(tmp_path, capsys):
    out = tmp_path / "results"
    argv = ["reproduce", "--rows", "reinforce", "--seeds", "0", "1", "--timesteps", "200", "--eval-freq", "100",
            "--eval-episodes", "1", "--final-episodes", "1", "--workers", "1", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    capsys.readouterr()
    result = out / "runs" / "reinforce" / "seed1" / "result.json"
    result.write_text(result.read_text()[:40])
    assert main(["table", str(out)]) == 0
    captured = capsys.readouterr()
    assert "runs/reinforce/seed1 is left out: result.json is unreadable" in captured.err
    assert "| REINFORCE without GAE | 1 |" in captured.out


@pytest.mark.parametrize(("make", "message"), [
    (lambda: Reinforce("MlpPolicy", "Pendulum-v1", gamma=0), r"gamma=0 is out of range"),
    (lambda: Reinforce("MlpPolicy", "Pendulum-v1", learning_rate=float("nan")), r"learning_rate=nan is invalid"),
    (lambda: GAEReinforce("MlpPolicy", "Pendulum-v1", gae_lambda=1.5), r"gae_lambda=1.5 is out of range"),
    (lambda: GAEReinforce("MlpPolicy", "Pendulum-v1", critic_target="td"), r"critic_target='td' is invalid"),
    (lambda: OneStepActorCritic("MlpPolicy", "Pendulum-v1", online="yes"), r"online='yes' is invalid"),
    (lambda: Reinforce("MlpPolicy", "Pendulum-v1", max_grad_norm=-1), r"max_grad_norm=-1 is invalid"),
    (lambda: ReportSAC("MlpPolicy", "Pendulum-v1", gamma=-0.5), r"gamma=-0.5 is out of range"),
    (lambda: ReportSAC("MlpPolicy", "Pendulum-v1", ent_coef="sometimes"), r"ent_coef='sometimes' is invalid"),
    (lambda: AUCEvalCallback("Pendulum-v1", eval_freq=0), r"eval_freq=0 is invalid"),
    (lambda: AUCEvalCallback("Pendulum-v1", n_eval_episodes=-2), r"n_eval_episodes=-2 is invalid"),
])  # fmt: skip
def test_the_python_api_refuses_in_one_sentence(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_the_result_json_of_a_run_is_whole(trained):
    result = json.loads((trained / "result.json").read_text())
    assert result["spec"]["algo"] == "reinforce" and result["spec"]["env_id"] == "Pendulum-v1"
    assert {"stable-baselines3", "torch", "gymnasium"} <= set(result["versions"])
