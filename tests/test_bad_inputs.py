"""A careless or hostile user's inputs: each is refused early in one sentence naming the culprit, never a traceback.

The command line: exit status 2 and one line on stderr; the Python API: a ValueError naming the argument.
"""

import json
import re
import zipfile
from pathlib import Path

import pytest
from stable_baselines3 import PPO

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce, ReportSAC, registry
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
    "table of no folder": (["table", "no/such/folder"], r"no/such/folder is not a folder: give a results folder of reproduce"),
    "plot of no folder": (["plot", "no/such/folder"], r"no/such/folder is not a folder: give a results folder of reproduce"),
    "unknown row": (["reproduce", "--rows", "dqn", "--dry-run"], r"unknown rows \['dqn'\]"),
    "negative reproduce seed": (["reproduce", "--seeds", "-3", "--dry-run"], r"--seeds: expected a seed"),
    "zero workers": (["reproduce", "--workers", "0", "--dry-run"], r"--workers: expected an integer >= 1"),
    "unknown sac engine": (["reproduce", "--sac-backend", "tf", "--dry-run"], r"invalid choice: 'tf'"),
    "zero reproduce timesteps": (["reproduce", "--timesteps", "0"], r"--timesteps: expected an integer >= 1"),
    "ray retries": (["reproduce", "--backend", "ray", "--max-retries", "-1", "--rows", "reinforce", "--seeds", "0"],
                    r"--max-retries: expected an integer >= 0, got -1"),
    "local retries": (["reproduce", "--max-retries", "-1", "--rows", "reinforce", "--seeds", "0"],
                      r"--max-retries: expected an integer >= 0, got -1"),
    "fractional seed": (["reproduce", "--seeds", "1.5", "--dry-run"], r"--seeds: expected a seed in 0..2\*\*32-1, got '1.5'"),
    "budget of no number": (["reproduce", "--timesteps", "many"], r"--timesteps: expected an integer >= 1, got 'many'"),
    "reproduce budget override": (["reproduce", "--rows", "reinforce", "--seeds", "0", "-p", "n_timesteps=5"],
                                  r"override n_timesteps=5 is not taken by reproduce: every run trains --timesteps"),
    "unknown policy": (["-p", "policy=Foo"], r"policy=.Foo. is invalid: Reinforce accepts CnnPolicy, MlpPolicy, MultiInput"),
    # What SB3 (or VecNormalize, or the schedule) has no meaning for, named before anything is built
    "negative eval freq": (["--eval-freq", "-5"], r"--eval-freq: expected an integer >= 0, got -5"),
    "infinite budget": (["-p", "n_timesteps=inf"], r"n_timesteps=inf is invalid: expected a whole number of timesteps >= 1"),
    "budget past float": (["-p", "n_timesteps=1e400"], r"n_timesteps=inf is invalid"),
    "nan budget": (["-p", "n_timesteps=nan"], r"n_timesteps=nan is invalid"),
    "negative budget": (["-p", "n_timesteps=-5"], r"n_timesteps=-5 is invalid"),
    "fractional budget": (["-p", "n_timesteps=0.5"], r"n_timesteps=0.5 is invalid"),
    "normalize clip zero": (["-p", "normalize=dict(clip_obs=0)"], r"normalize clip_obs=0 is invalid: expected a number"),
    "normalize clip reward": (["-p", "normalize={clip_reward: -1}"], r"normalize clip_reward=-1 is invalid"),
    "normalize gamma": (["-p", "normalize={gamma: 2}"], r"normalize gamma=2 is out of range: accepted values are in \(0, 1\]"),
    "normalize epsilon": (["-p", "normalize=dict(epsilon=0.0)"], r"normalize epsilon=0.0 is invalid: expected a finite"),
    "normalize flag": (["-p", "normalize=dict(norm_obs='yes')"], r"normalize norm_obs='yes' is invalid: expected true or"),
    "normalize training": (["-p", "normalize=dict(training=False)"], r"normalize has an unknown key 'training'"),
    "schedule of no number": (["-p", "learning_rate=lin_1e-3e"],
                              r"learning_rate='lin_1e-3e' is a string where .*: '1e-3e' is not a finite number"),
    "empty schedule": (["-p", "learning_rate=lin_"], r"learning_rate='lin_' is a string where .*: '' is not a finite number"),
    "infinite schedule": (["-p", "learning_rate=lin_1e400"], r"'1e400' is not a finite number"),
    "critic schedule": (["-p", "critic_learning_rate=lin_."], r"critic_learning_rate='lin_\.' .*'\.' is not a finite number"),
    "boolean envs": (["-p", "n_envs=true"], r"n_envs=True is invalid: expected an integer >= 1"),
    "frame stack": (["-p", "frame_stack=-1"], r"frame_stack=-1 is invalid: expected an integer >= 1 or null"),
    "number as a keyword": (["-p", "policy_kwargs={1: 2}"], r"policy_kwargs: the key 1 is not a keyword name"),
    "null as an env keyword": (["-p", "env_kwargs={null: 1}"], r"env_kwargs has the key None: expected keyword names"),
    "policy not a name": (["-p", "policy=5"], r"policy=5 is invalid: expected a policy name"),
    "abstract callback": (["-p", "callback=stable_baselines3.common.callbacks.BaseCallback"],
                          r"callback: 'stable_baselines3.common.callbacks.BaseCallback' is abstract"),
    "quoted class": (["-p", "policy_kwargs=dict(activation_fn='nn.ReLU')"],
                     r"policy_kwargs: activation_fn='nn.ReLU' is a string: write the class unquoted"),
    "not YAML": (["-p", "policy_kwargs=dict(**{'net_arch': [8]})"], r"policy_kwargs: the key None is not a keyword name"),
    "trust nothing": (["--trust", ""], r"argument --trust: '' is not a package name"),
    "trust a path": (["--trust", "../x"], r"argument --trust: '../x' is not a package name"),
    "sac auto of no number": ([*TRAIN[:1], "sac_auto", *TRAIN[2:], "-p", "ent_coef=auto_abc"],
                              r"ent_coef='auto_abc' is invalid: expected 'auto', 'auto_<initial value>'"),
    "sac auto negative": ([*TRAIN[:1], "sac_auto", *TRAIN[2:], "-p", "ent_coef=auto_-1"], r"ent_coef='auto_-1' is invalid"),
    "sac auto zero": ([*TRAIN[:1], "sac_auto", *TRAIN[2:], "-p", "ent_coef=auto_0"], r"ent_coef='auto_0' is invalid"),
    "sac auto of a typo": ([*TRAIN[:1], "sac_auto", *TRAIN[2:], "-p", "ent_coef=automatic"],
                           r"ent_coef='automatic' is invalid"),
    "sac auto digit groups": ([*TRAIN[:1], "sac_auto", *TRAIN[2:], "-p", "ent_coef=auto_1_0"], r"ent_coef='auto_1_0' is in"),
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


# A results folder is a ledger: what a config file may import, evaluate, or make meaningless is checked before use


@pytest.mark.parametrize(("key", "path"), [
    ("callback", "rl_zoo3.benchmark.Anything"),  # a script of a trusted package: importing it benchmarks
    ("env_wrapper", "rl_zoo3.benchmark.Anything"),
    ("callback", "gymnasium.wrappersx.Anything"),  # prefixes match whole module components
    ("callback", "stable_baselines3.common.env_util.Anything"),
    ("env_wrapper", "sb3_hopper.run.Anything"),
])  # fmt: skip
def test_a_config_imports_only_from_wrapper_and_callback_modules(key, path, tmp_path, capsys, monkeypatch):
    import importlib

    from sb3_hopper.configs import load_entry

    # The wrapper and callback modules of gymnasium, SB3, rl_zoo3 and ours are accepted
    text = (
        "Pendulum-v1:\n  n_timesteps: 200\n  env_wrapper:\n    - gymnasium.wrappers.TimeLimit: {max_episode_steps: 50}\n"
        "    - stable_baselines3.common.monitor.Monitor\n    - rl_zoo3.wrappers.ActionSmoothingWrapper\n"
        "  callback: {stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes: {max_episodes: 3}}\n"
    )
    entry = load_entry("reinforce", "Pendulum-v1", config(tmp_path, text))
    # (rl_zoo3, once imported, puts its PatchedTimeLimit in gymnasium.wrappers)
    assert [cls.__name__.removeprefix("Patched") for cls, _ in entry.env_wrapper] == ["TimeLimit", "Monitor",
                                                                                       "ActionSmoothingWrapper"]  # fmt: skip
    assert [type(callback).__name__ for callback in entry.make_callbacks()] == ["StopTrainingOnMaxEpisodes"]
    # Any other module is refused before it is imported
    imported = []

    def spy(name, *args, **kwargs):
        imported.append(name)
        raise ImportError(f"the spy refuses {name}")

    monkeypatch.setattr(importlib, "import_module", spy)
    assert exit_code([*TRAIN, "-p", f"{key}={path}", "--log-dir", str(tmp_path / "logs")]) == 2
    err = capsys.readouterr().err
    assert imported == [], imported  # refused before its module is imported
    assert len(err.strip().splitlines()) == 1, err
    package = path.split(".")[0]
    assert f"{key}: {path!r} is not from a trusted package or module: accepted are the classes of gymnasium.wrappers," in err
    assert "rl_zoo3.callbacks, rl_zoo3.wrappers, sb3_hopper.callbacks" in err and f"--trust {package}" in err, err
    # A package the user trusts is trusted whole: its module is imported (here, by the spy, which refuses it)
    assert exit_code([*TRAIN, "-p", f"{key}={path}", "--trust", package, "--log-dir", str(tmp_path / "logs")]) == 2
    assert imported == [path.rpartition(".")[0]] and f"cannot import {path!r} (the spy refuses" in capsys.readouterr().err


def test_evaluate_takes_trust_for_a_run_trained_with_it(tmp_path, capsys, monkeypatch):
    (tmp_path / "sb3_hopper_test_same.py").write_text("import gymnasium as gym\n\nclass Same(gym.Wrapper):\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    path = config(tmp_path, "Pendulum-v1:\n  n_timesteps: 200\n  env_wrapper: sb3_hopper_test_same.Same\n")
    argv = ["train", "reinforce", "--env", "Pendulum-v1", "--config", path, "--trust", "sb3_hopper_test_same",
            "--eval-freq", "0", "--verbose", "0", "--final-eval-episodes", "1",
            "--log-dir", str(tmp_path / "logs")]  # fmt: skip
    assert exit_code(argv) == 0
    run = tmp_path / "logs" / "reinforce_Pendulum-v1_seed0"
    capsys.readouterr()
    # Trust is never read from the folder: without --trust, one line naming it
    assert exit_code(["evaluate", str(run), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--trust sb3_hopper_test_same" in err and "Traceback" not in err, err
    assert exit_code(["evaluate", str(run), "--episodes", "1", "--trust", "sb3_hopper_test_same"]) == 0
    assert "reinforce on Pendulum-v1" in capsys.readouterr().out


@pytest.mark.parametrize(("text", "message"), [
    ("Pendulum-v1: [1, 2]\n", r"entry 'Pendulum-v1' of .* is \[1, 2\]: expected a mapping"),
    ("Pendulum-v1: just words\n", r"is 'just words': expected a mapping"),
    ("Pendulum-v1:\n  n_timesteps: 200\n  1: 2\n", r"the key 1 is not a name"),
    ("Pendulum-v1:\n  n_timesteps: 200\n  null: 2\n", r"the key None is not a name"),
    ("Pendulum-v1:\n  n_timesteps: .inf\n", r"n_timesteps=inf is invalid: expected a whole number of timesteps >= 1"),
    ("Pendulum-v1:\n  n_timesteps: !!float 1e400\n", r"n_timesteps=inf is invalid"),
    ("Pendulum-v1:\n  n_timesteps: 1e400\n", r"n_timesteps='1e400' is invalid"),  # a string to YAML, inf to float()
    ("Pendulum-v1:\n  n_timesteps: .nan\n", r"n_timesteps=nan is invalid"),
    ("Pendulum-v1:\n  n_timesteps: 0\n", r"n_timesteps=0 is invalid"),
    ("Pendulum-v1:\n  n_timesteps: true\n", r"n_timesteps=True is not a number"),
    (f"Pendulum-v1:\n  n_timesteps: {'9' * 400}\n", r"n_timesteps=9{10,}.* is invalid"),  # past float's range
    (f"Pendulum-v1:\n  n_timesteps: {'9' * 5000}\n", r"is not valid YAML: ValueError: Exceeds the limit"),
    ("Pendulum-v1:\n  n_timesteps: 200\n  x: " + "[" * 3000 + "]" * 3000 + "\n", r"is not valid YAML: RecursionError"),
    ("Pendulum-v1:\n  n_timesteps: 200\n  normalize: {gamma: {a: {b: {c: {d: 1}}}}}\n",
     r"normalize gamma=\{'a': \{'b': \{'c': \{\.\.\.\}\}\}\} is out of range"),
    ("Pendulum-v1:\n  n_timesteps: 200\n  x: &a [*a]\n", r"'x' holds more than 100000 values"),  # a list inside itself
], ids=["list entry", "string entry", "number key", "null key", "inf budget", "float past range", "string past range",
        "nan budget", "zero budget", "boolean budget", "400 digits", "5000 digits", "3000 levels", "deep normalize",
        "recursive value"])  # fmt: skip
def test_a_config_entry_of_the_wrong_shape_is_a_sentence(text, message, tmp_path):
    from sb3_hopper.common.config import ConfigError
    from sb3_hopper.configs import load_entry

    with pytest.raises(ConfigError, match=message) as error:
        load_entry("reinforce", "Pendulum-v1", config(tmp_path, text))
    assert len(str(error.value)) < 1000 and "\n" not in str(error.value)


def test_a_config_file_too_large_or_not_text_is_a_sentence(tmp_path):
    from sb3_hopper.common.config import ConfigError
    from sb3_hopper.configs import load_entry

    big = tmp_path / "big.yml"
    big.write_text("Pendulum-v1:\n  n_timesteps: 200\n  x: '" + "a" * (1 << 20) + "'\n")
    with pytest.raises(ConfigError, match=r"big.yml' has \d+ bytes: accepted are config files of up to 1048576"):
        load_entry("reinforce", "Pendulum-v1", big)
    binary = tmp_path / "binary.yml"
    binary.write_bytes(b"\xff\xfe\x00\x01" * 10)
    with pytest.raises(ConfigError, match=r"binary.yml' is not valid YAML"):
        load_entry("reinforce", "Pendulum-v1", binary)
    with pytest.raises(ConfigError, match=r"config file '/dev/null' is not a regular file"):
        load_entry("reinforce", "Pendulum-v1", "/dev/null")
    with pytest.raises(ConfigError, match=r"config file 'x+\.\.\.x+' does not exist"):  # too long a name: not OSError
        load_entry("reinforce", "Pendulum-v1", "x" * 5000)


@pytest.mark.parametrize("engine", ["sb3", "sbx"])
def test_sac_takes_a_frozen_target_and_collecting_without_training_as_sb3_does(engine):
    # SB3's SAC takes tau=0 (the target never moves) and gradient_steps=0 (no update), and its own tests use them
    if engine == "sbx":
        pytest.importorskip("sbx")
    from sb3_hopper.sac import sac_class

    cls = sac_class(engine)
    small = dict(batch_size=32, buffer_size=1000, start_steps=50, learning_starts=50, train_freq=10,
                 policy_kwargs=dict(net_arch=[16]), seed=0)  # fmt: skip
    frozen = cls("MlpPolicy", "Pendulum-v1", tau=0, gradient_steps=1, **small)
    if engine == "sb3":
        target = [parameter.clone() for parameter in frozen.critic_target.parameters()]
        critic = [parameter.clone() for parameter in frozen.critic.parameters()]
    else:
        target, critic = frozen.policy.qf_state.target_params, frozen.policy.qf_state.params
    frozen.learn(100)
    assert frozen._n_updates == 5
    if engine == "sb3":
        import torch as th

        assert all(th.equal(a, b) for a, b in zip(target, frozen.critic_target.parameters(), strict=True))
        assert not all(th.equal(a, b) for a, b in zip(critic, frozen.critic.parameters(), strict=True))
    else:
        import jax

        def same(a, b):
            leaves = zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True)
            return all(bool((x == y).all()) for x, y in leaves)

        assert same(target, frozen.policy.qf_state.target_params) and not same(critic, frozen.policy.qf_state.params)
    collecting = cls("MlpPolicy", "Pendulum-v1", gradient_steps=0, **small).learn(100)
    assert collecting._n_updates == 0 and collecting.replay_buffer.size() == 100


# (algorithm, the conf file's text, the message): what rl_zoo3 would run or import, or our parser refuses
RUNS_CODE = "__import__('os').system('touch PWNED')"
ZOO_CASES = {
    "code in policy_kwargs": ("ppo", f'  policy_kwargs: "dict(net_arch=[{RUNS_CODE}])"\n',
                              r"ppo entry 'Pendulum-v1' of '.*conf.yml': policy_kwargs: .* is not allowed in"),
    "code in normalize": ("ppo", f'  normalize: "{RUNS_CODE}"\n', r"normalize: .* is not allowed in"),
    "code in monitor_kwargs": ("sac", f'  monitor_kwargs: "dict(info_keywords=({RUNS_CODE},))"\n',
                               r"monitor_kwargs: .* is not allowed in"),
    "code in replay_buffer_kwargs": ("sac", f'  replay_buffer_kwargs: "{RUNS_CODE}"\n', r"replay_buffer_kwargs: .* is not"),
    "a builtin as replay buffer": ("sac", "  replay_buffer_class: exit\n",
                                   r"replay_buffer_class='exit' is not a replay buffer class rl_zoo3 knows"),
    "code in another entry": ("ppo", f'CartPole-v1:\n  policy_kwargs: "{RUNS_CODE}"\n',
                              r"ppo entry 'CartPole-v1' of .*policy_kwargs: .* is not allowed"),
    "a script as a wrapper": ("ppo", "  env_wrapper: rl_zoo3.benchmark.Anything\n",
                              r"env_wrapper: 'rl_zoo3.benchmark.Anything' is not from a trusted package or module"),
    "os as a callback": ("ppo", "  callback: {os.system: {command: 'touch PWNED'}}\n", r"callback: 'os.system' is not from"),
    "a vec env wrapper": ("ppo", "  vec_env_wrapper: builtins.Anything\n", r"vec_env_wrapper: 'builtins.Anything' is not"),
    "a dotted policy": ("ppo", "  policy: os.path.Policy\n", r"policy: 'os.path.Policy' is not from a trusted package"),
    "a schedule of no number": ("ppo", "  learning_rate: lin_1e-3e\n", r"learning_rate='lin_1e-3e' .*is not a finite number"),
    "an empty schedule": ("ppo", "  clip_range: lin_\n", r"clip_range='lin_' .*'' is not a finite number"),
    "sac auto of no number": ("sac", "  ent_coef: auto_abc\n", r"ent_coef='auto_abc' is invalid: expected 'auto'"),
    "an infinite budget": ("ppo", "  n_timesteps: .inf\n", r"n_timesteps=inf is invalid"),
    "normalize out of range": ("ppo", "  normalize: {clip_obs: 0}\n", r"normalize clip_obs=0 is invalid"),
    "an entry not a mapping": ("ppo", "CartPole-v1: [1]\n", r"ppo entry 'CartPole-v1' of .* is \[1\]: expected a mapping"),
    "ours: an unknown key": ("reinforce", "  n_critic_update: 3\n", r"unknown hyperparameter 'n_critic_update'"),
    "ours: a wrong budget": ("reinforce", "  n_timesteps: 0\n", r"reinforce entry 'Pendulum-v1' of .*n_timesteps=0 is inv"),
    "a python conf file": ("ppo", None, r"--conf-file 'conf.py' is not a YAML file \(\.yml or \.yaml\): rl_zoo3 would run"),
    "a module as conf file": ("ppo", None, r"--conf-file 'os' is not a YAML file"),
}  # fmt: skip


def zoo_config(tmp_path, text):
    """A conf file of an entry for Pendulum-v1 with ``text`` added (a key given twice: YAML keeps the last)."""
    path = tmp_path / "conf.yml"
    path.write_text(f"Pendulum-v1:\n  n_timesteps: 200\n  policy: MlpPolicy\n{text}")
    return path


@pytest.mark.parametrize("case", ZOO_CASES)
def test_zoo_train_refuses_a_config_that_rl_zoo3_would_run_or_our_parser_refuses(case, tmp_path, capsys, monkeypatch):
    rl_zoo3_train = pytest.importorskip("rl_zoo3.train")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(rl_zoo3_train, "train", lambda: pytest.fail("rl_zoo3 was called"))
    algo, text, message = ZOO_CASES[case]
    if text is None:
        conf = "conf.py" if "python" in case else "os"
        (tmp_path / "conf.py").write_text(f"{RUNS_CODE}\nhyperparams = {{}}\n")
    else:
        conf = str(zoo_config(tmp_path, text))
    assert exit_code(["zoo", "train", "--algo", algo, "--env", "Pendulum-v1", "--conf-file", conf, "-f", "logs"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sb3-hopper zoo: error: ") and len(err.strip().splitlines()) == 1, err
    assert re.search(message, err), err
    assert not (tmp_path / "PWNED").exists() and not (tmp_path / "logs").exists()


def test_zoo_takes_trust_and_passes_rl_zoo3_the_rest(tmp_path, capsys, monkeypatch):
    rl_zoo3_train = pytest.importorskip("rl_zoo3.train")
    import sys

    called = []
    monkeypatch.setattr(rl_zoo3_train, "train", lambda: called.append(list(sys.argv)))
    (tmp_path / "sb3_hopper_test_same.py").write_text("import gymnasium as gym\n\nclass Same(gym.Wrapper):\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    conf = str(zoo_config(tmp_path, "  env_wrapper: sb3_hopper_test_same.Same\n"))
    argv = ["zoo", "train", "--algo", "reinforce", "--env", "Pendulum-v1", "--conf-file", conf]
    assert exit_code(argv) == 2 and called == []
    err = capsys.readouterr().err
    assert "env_wrapper: 'sb3_hopper_test_same.Same' is not from a trusted" in err and "--trust sb3_hopper_test_same" in err
    assert exit_code([*argv, "--trust", "sb3_hopper_test_same", "-n", "100"]) == 0
    assert called == [["rl_zoo3 train", *argv[2:], "-n", "100"]]  # ours taken out, the rest as given


def test_zoo_schedules_and_auto_coefficients_name_their_key(tmp_path, capsys, monkeypatch):
    pytest.importorskip("rl_zoo3")
    from rl_zoo3.exp_manager import ExperimentManager

    from sb3_hopper.common.config import ConfigError
    from sb3_hopper.zoo import register

    register()
    cases = [
        ({"learning_rate": "lin_1e-3e"}, r"learning_rate='lin_1e-3e' is a string where .*: '1e-3e' is not a finite number"),
        ({"learning_rate": "lin_"}, r"learning_rate='lin_' .*'' is not a finite number"),
        ({"learning_rate": "abc"}, r"learning_rate='abc' is a string where a number or a schedule 'lin_<value>' belongs"),
        ({"critic_learning_rate": "lin_x"}, r"critic_learning_rate='lin_x' .*'x' is not a finite number"),
        ({"clip_range": "lin_1_0"}, r"clip_range='lin_1_0'"),
        ({"ent_coef": "auto_abc"}, r"ent_coef='auto_abc' is invalid: expected 'auto'"),
        ({"ent_coef": "auto_-1"}, r"ent_coef='auto_-1' is invalid"),
    ]
    for hyperparams, message in cases:
        with pytest.raises(ConfigError, match=message):
            ExperimentManager._preprocess_schedules(hyperparams)
    # A value of rl_zoo3's -params (which it evaluates: the user's own code) through rl_zoo3's loop
    monkeypatch.chdir(tmp_path)
    argv = ["zoo", "train", "--algo", "reinforce", "--env", "Pendulum-v1", "--conf-file", str(PENDULUM_CONFIG),
            "-params", "learning_rate:'lin_1e-3e'", "-f", "logs", "--verbose", "0"]  # fmt: skip
    assert exit_code(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("sb3-hopper zoo: error: the hyperparameters: learning_rate='lin_1e-3e'"), err


def test_zoo_enjoy_refuses_a_run_folder_whose_files_would_run_code(tmp_path, capsys, monkeypatch):
    pytest.importorskip("rl_zoo3")
    from collections import OrderedDict

    import yaml
    from torch import nn

    from sb3_hopper.zoo import check_zoo_run

    # What rl_zoo3 writes (OrderedDicts, tuples, a torch class of -params) is read
    saved = tmp_path / "saved"
    saved.mkdir()
    written = OrderedDict([("n_timesteps", 200), ("policy_kwargs", {"activation_fn": nn.ReLU}), ("train_freq", (1, "step"))])
    (saved / "config.yml").write_text(yaml.dump(written))
    (saved / "args.yml").write_text(yaml.dump(OrderedDict([("env_kwargs", None), ("algo", "sac")])))
    check_zoo_run(saved)

    monkeypatch.chdir(tmp_path)
    run = tmp_path / "logs" / "reinforce" / "Pendulum-v1_1"
    (run / "Pendulum-v1").mkdir(parents=True)
    (run / "Pendulum-v1.zip").write_bytes(b"")
    plain = "!!python/object/apply:collections.OrderedDict\n- - - n_timesteps\n    - 200\n"
    cases = [
        ("config.yml", "!!python/object/apply:os.system ['touch PWNED']\n", r"config.yml' is not a file that rl_zoo3 writes"),
        ("config.yml", f'{plain}  - - normalize\n    - "{RUNS_CODE}"\n', r"normalize: .* is not allowed in"),
        ("config.yml", f"{plain}  - - env_wrapper\n    - rl_zoo3.benchmark.Anything\n", r"is not from a trusted package"),
        ("args.yml", "env_kwargs: !!python/object/apply:os.system ['touch PWNED']\n", r"args.yml' is not a file that"),
    ]
    for name, text, message in cases:
        for other in ("config.yml", "args.yml"):
            (run / "Pendulum-v1" / other).write_text(text if other == name else "{}\n")
        argv = ["zoo", "enjoy", "--algo", "reinforce", "--env", "Pendulum-v1", "-f", "logs", "--exp-id", "1", "--no-render"]
        assert exit_code(argv) == 2, name
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert err.startswith("sb3-hopper zoo: error: ") and re.search(message, err), err
        assert not (tmp_path / "PWNED").exists()


BOMB = "".join(f"a{i}: &a{i} [{', '.join([f'*a{i - 1}' if i else 'lol'] * 9)}]\n" for i in range(9))
BOMB_SCRIPT = """
import json, resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))  # a regression fails on memory instead of taking the machine
from sb3_hopper.cli import main
times = {}
for path in sys.argv[1:]:
    start = time.perf_counter()
    code = main(["train", "reinforce", "--env", "Pendulum-v1", "--config", path, "--eval-freq", "0", "--verbose", "0",
                 "--log-dir", path + ".logs"])
    times[path] = (code, time.perf_counter() - start)
print(json.dumps(times))
"""


def test_a_yaml_alias_bomb_is_a_bounded_line_within_seconds(tmp_path):
    # "Billion laughs": 9**9 strings in nine lines. Printing the value (or copying it) expands every alias: in a
    # separate process, bounded in time and memory, so that a regression fails instead of taking the machine
    import subprocess
    import sys

    places = {"unknown": "  junk: *a8\n", "policy_kwargs": "  policy_kwargs: *a8\n", "env_kwargs": "  env_kwargs: *a8\n",
              "env_kwargs_key": "  env_kwargs: {g: *a8}\n", "n_timesteps": ""}  # fmt: skip
    paths = []
    for name, line in places.items():
        budget = "*a8" if name == "n_timesteps" else "200"
        paths.append(config(tmp_path, f"{BOMB}Pendulum-v1:\n  n_timesteps: {budget}\n{line}"))
    done = subprocess.run([sys.executable, "-c", BOMB_SCRIPT, *paths], capture_output=True, text=True, timeout=60)
    times = json.loads(done.stdout.strip().splitlines()[-1])
    lines = done.stderr.strip().splitlines()
    assert len(lines) == len(paths), done.stderr[-2000:]
    for path, line in zip(paths, lines, strict=True):
        code, seconds = times[path]
        assert code == 2 and seconds < 2 and len(line) < 1000, (path, code, seconds, line[:300])
        assert "holds more than 100000 values once its YAML aliases are expanded" in line, line[:300]


RUN_BOMB_SCRIPT = """
import json, resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))  # a regression fails on memory instead of taking the machine
from sb3_hopper.cli import main
times = {}
for argv in json.loads(sys.argv[1]):
    start = time.perf_counter()
    code = main(argv)
    times[argv[0]] = (code, time.perf_counter() - start)
print(json.dumps(times))
"""


def test_a_runs_config_yml_alias_bomb_is_bounded_in_table_and_evaluate(tmp_path):
    # A run's config.yml, read by `table` (its entry keys) and `evaluate` (its entry), is bounded as a --config file is:
    # the table ran 90 s before a MemoryError, and evaluate blamed the packaged config file. In a separate process,
    # bounded in time and memory, so that a regression fails instead of taking the machine
    import subprocess
    import sys

    out = tmp_path / "results"
    small = ["--env", "Pendulum-v1", "--rows", "reinforce", "--seeds", "0", "1", "--timesteps", "400", "--eval-freq",
             "200", "--eval-episodes", "1", "--final-episodes", "1", "--eval-envs", "1", "--workers", "1"]  # fmt: skip
    assert main(["reproduce", *small, "--out", str(out)]) == 0
    run = out / "runs" / "reinforce" / "seed1"
    kept = "".join(line for line in (run / "config.yml").read_text().splitlines(True) if line.startswith(("algo", "env")))
    indented = "".join(f"  {line}" for line in BOMB.splitlines(True))
    (run / "config.yml").write_text(f"{kept}seed: 1\nhyperparams:\n{indented}")
    argvs = [["table", str(out)], ["evaluate", str(run), "--episodes", "1"]]
    done = subprocess.run([sys.executable, "-c", RUN_BOMB_SCRIPT, json.dumps(argvs)], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    times = json.loads(done.stdout.strip().splitlines()[-1])
    assert times["table"][0] == 0 and times["table"][1] < 10, (times, done.stderr[-2000:])
    assert times["evaluate"][0] == 2 and times["evaluate"][1] < 10, (times, done.stderr[-2000:])
    (left_out,) = [line for line in done.stderr.splitlines() if "is left out" in line]
    assert "runs/reinforce/seed1 is left out: config.yml: 'hyperparams' holds more than 100000 values" in left_out
    (refused,) = [line for line in done.stderr.splitlines() if line.startswith("sb3-hopper evaluate: error")]
    assert f"{str(run / 'config.yml')!r}: 'hyperparams' holds more than 100000 values" in refused  # the run's file
    assert len(refused) < 1000 and "zoo_configs" not in refused


@pytest.mark.parametrize("algo", sorted({*registry.TUNED_NAMES, "ppo_zoo"}))
def test_an_env_id_missing_from_a_tuned_file_fails_before_anything_is_built(algo, tmp_path, capsys, monkeypatch):
    import sb3_hopper.configs as configs

    monkeypatch.setattr(configs, "make_vec_env", lambda *a, **k: pytest.fail("an env was built"))
    out = tmp_path / "out"
    argv = ["reproduce", "--env", "Swimmer-v4", "--rows", algo, "--seeds", "0", "--timesteps", "2000", "--out", str(out)]
    assert exit_code(argv) == 2
    error = capsys.readouterr().err
    assert re.search(rf"no entry for 'Swimmer-v4' in '[^']*{registry.REGISTRY[algo].config}\.yml': available entries "
                     r"are Hopper-v4, Hopper-v5", error), error  # fmt: skip
    assert "Traceback" not in error and not out.exists()
