"""The `sb3-hopper` command: train, evaluate, errors."""

import importlib.util
import io
import json
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from sb3_hopper import OneStepActorCritic, Reinforce, cli, registry
from sb3_hopper.cli import RUN_FILES, build_parser, main
from sb3_hopper.zoo import INSTALL_HINT

# Our on-policy entries: each has a Pendulum-v1 and a CartPole-v1 entry of a budget of seconds
ON_POLICY = tuple(name for name in registry.TRAIN_NAMES if registry.REGISTRY[name].family == registry.POLICY_GRADIENT)


def test_train_on_hopper_writes_every_file_and_evaluate_reads_them(tmp_path, capsys):
    args = ["--env", "Hopper-v4", "--timesteps", "2000", "--eval-freq", "1000", "--eval-episodes", "2"]
    args += ["--final-eval-episodes", "3", "--log-dir", str(tmp_path), "--verbose", "0", "-p", "n_critic_updates=5"]
    assert main(["train", "gae_reinforce", *args]) == 0
    run_dir = tmp_path / "gae_reinforce_Hopper-v4_seed0"
    assert {path.name for path in run_dir.iterdir()} >= set(RUN_FILES)
    result = json.loads((run_dir / "result.json").read_text())
    assert f"{result['performance']:.1f} +/- {result['performance_std']:.1f}" in capsys.readouterr().out
    assert result["weights"] == "best" and result["row"] == "gae_reinforce"
    config = yaml.safe_load((run_dir / "config.yml").read_text())
    assert config["hyperparams"]["n_critic_updates"] == 5 and config["hyperparams"]["gae_lambda"] == 0.95
    assert config["resolved"]["n_critic_updates"] == 5 and config["resolved"]["critic_target"] == "monte_carlo"
    assert config["resolved"]["learning_rate"] == 3e-4 and config["resolved"]["handle_timeout_termination"] is True
    assert list(np.load(run_dir / "evaluations.npz")["timesteps"]) == [1000, 2000]
    assert "train/value_loss" in (run_dir / "progress.csv").read_text().splitlines()[0]
    assert Reinforce.load(run_dir / "model.zip").num_timesteps == result["timesteps"] >= 2000

    assert main(["evaluate", str(run_dir), "--episodes", "2", "--seeds", "0", "1"]) == 0
    out = capsys.readouterr().out
    assert "seed 0:" in out and "seed 1:" in out and "over 4 episodes" in out
    assert main(["evaluate", str(run_dir / "best_model.zip"), "--episodes", "1"]) == 0


def test_evaluate_reads_the_statistics_saved_with_the_weights(tmp_path, monkeypatch):
    args = ["train", "gae_reinforce", "--env", "Hopper-v4", "--timesteps", "600", "--eval-freq", "300"]
    args += ["--eval-episodes", "1", "--final-eval-episodes", "1", "--log-dir", str(tmp_path), "--verbose", "0"]
    assert main([*args, "-p", "normalize=True", "n_critic_updates=1"]) == 0
    run_dir = tmp_path / "gae_reinforce_Hopper-v4_seed0"
    loaded = []
    load = cli.VecNormalize.load
    monkeypatch.setattr(cli.VecNormalize, "load", lambda path, venv: loaded.append(Path(path).name) or load(path, venv))
    # The best weights with their own statistics, the final weights with the run's last ones
    assert main(["evaluate", str(run_dir / "best_model.zip"), "--episodes", "1", "--seeds", "0"]) == 0
    assert main(["evaluate", str(run_dir), "--episodes", "1", "--seeds", "0"]) == 0
    assert loaded == ["best_model_vecnormalize.pkl", "vecnormalize.pkl"]


def test_train_and_evaluate_on_envpool(tmp_path, capsys):
    pytest.importorskip("envpool")
    args = ["train", "gae_reinforce", "--env", "Hopper-v4", "--timesteps", "600", "--eval-freq", "300", "--eval-episodes", "1"]
    args += ["--final-eval-episodes", "2", "--log-dir", str(tmp_path), "--verbose", "0", "-p", "n_critic_updates=1"]
    assert main([*args, "--vec-env", "envpool", "--envpool-threads", "1"]) == 0
    run_dir = tmp_path / "gae_reinforce_Hopper-v4_seed0"
    assert yaml.safe_load((run_dir / "config.yml").read_text())["vec_env"] == "envpool"
    assert list(np.load(run_dir / "evaluations.npz")["timesteps"]) == [300, 600]
    assert main(["evaluate", str(run_dir), "--episodes", "2"]) == 0
    assert "over 2 episodes" in capsys.readouterr().out


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1"])
@pytest.mark.parametrize("algo", ON_POLICY)
def test_every_on_policy_entry_trains_on_the_small_tasks(algo, env_id, tmp_path):
    # The packaged entry as it is, on a tiny budget, evaluations and the best weights' final evaluation included
    argv = ["train", algo, "--env", env_id, "--timesteps", "300", "--eval-freq", "150", "--eval-episodes", "1",
            "--final-eval-episodes", "1", "--log-dir", str(tmp_path), "--verbose", "0"]  # fmt: skip
    assert main(argv) == 0
    run_dir = tmp_path / f"{algo}_{env_id}_seed0"
    assert {path.name for path in run_dir.iterdir()} >= set(RUN_FILES)
    result = json.loads((run_dir / "result.json").read_text())
    assert result["row"] == algo and result["env"] == env_id and result["timesteps"] >= 300
    assert result["weights"] == "best" and result["evaluations"] >= 2


def test_every_results_row_with_an_entry_is_a_train_name(tmp_path, monkeypatch):
    # A row of the results tables is a record's name: NAME_sbx (README's `sac_tuned_sbx`) is the entry NAME on SBX
    rows = {name for name, algo in registry.REGISTRY.items() if algo.config is not None}
    assert rows == set(registry.TRAIN_NAMES) > set(registry.CONFIG_NAMES)
    specs = {}

    def run(spec, run_dir, **kwargs):  # what `train` would run, by its run folder
        specs[run_dir.name] = spec
        return {}

    monkeypatch.setattr(cli, "run", run)
    for name in rows:
        cli.train(build_parser().parse_args(["train", name, "--log-dir", str(tmp_path)]))
        spec = specs[f"{name}_Hopper-v4_seed0"]
        assert spec.record.name == name  # the run's result row (result.json's "row") is the name trained
    spec = specs["sac_tuned_sbx_Hopper-v4_seed0"]
    assert spec.algo == "sac_tuned" and spec.options.engine == "sbx"  # config.yml's algo and sac_backend


def test_the_ddpg_row_trains_and_is_an_extra_row(tmp_path):
    args = build_parser().parse_args(["reproduce", "--extra-rows"])
    assert cli._protocol(args).rows[-4:] == ("a2c", "ppo", "td3", "ddpg_zoo")
    argv = ["train", "ddpg_zoo", "--env", "Pendulum-v1", "--timesteps", "200", "--eval-freq", "0",
            "--final-eval-episodes", "1", "--log-dir", str(tmp_path), "--verbose", "0",
            "-p", "learning_starts=100", "buffer_size=1000"]  # fmt: skip
    assert main(argv) == 0
    config = yaml.safe_load((tmp_path / "ddpg_zoo_Pendulum-v1_seed0" / "config.yml").read_text())
    assert config["hyperparams"]["noise_type"] == "normal" and "NormalActionNoise" in config["resolved"]["action_noise"]


@pytest.fixture
def cartpole_config(tmp_path):
    path = tmp_path / "cartpole.yml"
    path.write_text("CartPole-v1:\n  n_timesteps: 200\n  policy: MlpPolicy\n  n_critic_updates: 2\n")
    return path


def test_a_second_run_does_not_overwrite_the_first(tmp_path, cartpole_config):
    args = ["reinforce", "--env", "CartPole-v1", "--config", str(cartpole_config), "--eval-freq", "0",
            "--final-eval-episodes", "1", "--log-dir", str(tmp_path / "logs"), "--verbose", "0"]  # fmt: skip
    assert main(["train", *args]) == 0 and main(["train", *args]) == 0
    runs = sorted(path.name for path in (tmp_path / "logs").iterdir())
    assert runs == ["reinforce_CartPole-v1_seed0", "reinforce_CartPole-v1_seed0_2"]


def test_ctrl_c_saves_the_model(tmp_path, cartpole_config):
    args = ["one_step_ac", "--env", "CartPole-v1", "--config", str(cartpole_config), "--timesteps", "5000"]
    args += ["--eval-freq", "0", "--log-dir", str(tmp_path / "logs"), "--verbose", "0"]
    args += ["-p", "online=true", "callback=envs.InterruptAt", "--trust", "envs"]
    assert main(["train", *args]) == 130
    model = OneStepActorCritic.load(tmp_path / "logs" / "one_step_ac_CartPole-v1_seed0" / "model.zip")
    assert model.num_timesteps == 100 and model.online


@pytest.mark.parametrize(("argv", "message"), [
    (["train", "reinfroce"], "Did you mean 'reinforce'?"),
    (["train", "reinforce", "--env", "Pendulum-v0"], "no entry for 'Pendulum-v0'"),
    (["train", "reinforce", "-p", "n_critic_update=3"], "unknown hyperparameter 'n_critic_update'"),
    (["train", "reinforce", "-p", "gamma=2"], "gamma=2 is out of range"),
    (["train", "reinforce", "-p", "vf_coef=0.5"], "unknown hyperparameter 'vf_coef' for Reinforce: the critic has its own"),
    (["evaluate", "no/such/run"], "no model at"),
    (["train", "reinforce", "--envpool-threads", "2"], "--envpool-threads 2 needs --vec-env envpool"),
    (["train", "sac_tuned_sbx", "--sac-backend", "sb3"], "--sac-backend sb3 contradicts sac_tuned_sbx"),
])  # fmt: skip
def test_errors_exit_before_training(argv, message, tmp_path, capsys):
    assert exit_code([*argv, "--log-dir", str(tmp_path)] if argv[0] == "train" else argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not any(tmp_path.iterdir())


def exit_code(argv):
    """The exit status of ``sb3-hopper ARGV``: main's, or argparse's SystemExit's."""
    try:
        return main(argv)
    except SystemExit as error:
        return error.code


def test_help_on_every_subcommand(capsys):
    for command in (["--help"], ["train", "--help"], ["evaluate", "--help"], ["zoo", "--help"]):
        with pytest.raises(SystemExit) as error:
            main(command)
        assert error.value.code == 0
    out = capsys.readouterr().out
    assert all(name in out for name in ("reinforce", "gae_reinforce", "one_step_ac_online", "sac_auto", "sac_fixed"))


def test_without_rl_zoo3_a_clear_message(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rl_zoo3", None)
    assert main(["zoo", "train", "--algo", "reinforce"]) == 2
    assert INSTALL_HINT in capsys.readouterr().err


def test_a_budget_shorter_than_the_evaluation_period_scores_the_final_weights(tmp_path, capsys):
    # No periodic evaluation happened: no curve, no best weights; the final model is scored
    argv = ["train", "gae_reinforce", "--env", "Hopper-v4", "--timesteps", "300", "--final-eval-episodes", "2",
            "--log-dir", str(tmp_path), "--verbose", "0", "-p", "n_critic_updates=1"]  # fmt: skip
    assert main(argv) == 0
    result = json.loads((tmp_path / "gae_reinforce_Hopper-v4_seed0" / "result.json").read_text())
    assert result["weights"] == "final" and result["evaluations"] == 0 and result["auc"] is None
    assert "final weights evaluated over 2 episodes" in capsys.readouterr().out


def test_train_into_a_file_writes_plain_lines(tmp_path):
    # As `sb3-hopper train ... > log.txt 2>&1`: no progress bar, no colour, no carriage return; a line per evaluation
    argv = ["train", "gae_reinforce_tuned", "--env", "Hopper-v4", "--timesteps", "600", "--eval-freq", "300",
            "--eval-episodes", "1", "--final-eval-episodes", "1", "--log-dir", str(tmp_path),
            "-p", "n_critic_updates=1"]  # fmt: skip
    with (tmp_path / "log.txt").open("w") as log:
        subprocess.run([sys.executable, "-m", "sb3_hopper.cli", *argv], stdout=log, stderr=subprocess.STDOUT, check=True)
    out = (tmp_path / "log.txt").read_text()
    assert "\x1b" not in out
    assert "\r" not in out
    assert "it/s" not in out  # rich's bar, drawn into a file, is one line at the end, "100% ... 768/600 [ ... it/s ]"
    assert len(re.findall(r"^Eval num_timesteps=\d+, episode_reward=", out, flags=re.MULTILINE)) == 2
    assert re.search(r"evaluated over 1 episodes: -?[\d.]+ \+/- [\d.]+; run saved in ", out)
    # gymnasium's deprecation, once although each env made warns (Python forgets its "once" when filters change)
    assert out.count("The environment Hopper-v4 is out of date") == 1 and "WARN: The environment" in out


class _Stream(io.StringIO):
    """A text stream that is a terminal or not."""

    def __init__(self, terminal: bool) -> None:
        super().__init__()
        self.terminal = terminal

    def isatty(self) -> bool:
        return self.terminal


def test_the_progress_bar_on_a_terminal_only(monkeypatch):
    closed = io.StringIO()
    closed.close()
    for stream in (_Stream(False), io.StringIO(), closed, None):
        assert not cli.use_progress_bar(stream)
    assert not cli.use_progress_bar(_Stream(True), hidden=True)  # --no-progress-bar
    extras = importlib.util.find_spec("tqdm") and importlib.util.find_spec("rich")
    assert cli.use_progress_bar(_Stream(True)) == bool(extras)
    # The base install (no `experiments` extra): no bar, where SB3's ProgressBarCallback would raise ImportError
    monkeypatch.setitem(sys.modules, "rich", None)
    assert not cli.use_progress_bar(_Stream(True))


@pytest.mark.parametrize("terminal", [False, True])
def test_a_warning_once_and_without_colour_off_a_terminal(terminal, monkeypatch):
    monkeypatch.setattr(sys, "stderr", _Stream(terminal))
    shown = []
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = lambda message, *args, **kwargs: shown.append(str(message))
        before = warnings.showwarning
        with cli._plain_warnings():
            for _ in range(3):
                warnings.warn("\x1b[33mWARN: v4 is out of date\x1b[0m", DeprecationWarning, stacklevel=1)
            warnings.warn("another", UserWarning, stacklevel=1)
        assert warnings.showwarning is before  # nothing leaks out of the command
    coloured = "\x1b[33mWARN: v4 is out of date\x1b[0m"
    assert shown == [coloured if terminal else "WARN: v4 is out of date", "another"]


def test_a_whole_number_written_as_a_float_is_an_integer_on_the_command_line():
    from sb3_hopper.cli import build_parser

    args = build_parser().parse_args(["reproduce", "--timesteps", "1e6", "--eval-freq", "1e4", "--seeds", "0", "2.0"])
    assert args.timesteps == 1_000_000 and isinstance(args.timesteps, int) and args.eval_freq == 10_000
    assert args.seeds == [0, 2] and all(isinstance(seed, int) for seed in args.seeds)
