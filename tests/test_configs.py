"""zoo_configs/: every entry loads and builds its model; the report entries equal the defaults; bad input fails early."""

import inspect
from pathlib import Path

import pytest
import torch as th
import yaml
from stable_baselines3 import DDPG, PPO
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce, ReportSAC, registry
from sb3_hopper.common.config import ConfigError, LinearSchedule, parse_kwargs
from sb3_hopper.configs import RunOptions, config_dir, config_path, load_entry
from sb3_hopper.registry import POLICY_GRADIENT, REGISTRY, REPORT_NAMES, SAC, SB3_BASELINE, TUNED_NAMES

ALGOS = registry.CONFIG_NAMES
REPORT_ALGOS, TUNED_ALGOS = REPORT_NAMES, TUNED_NAMES
ENTRIES = [(algo, env_id) for algo in ALGOS for env_id in yaml.safe_load(config_path(algo).read_text())]
# The entries of the benchmark beyond Hopper (docs/results/benchmark.md): our two tuned REINFORCE entries and the
# PPO anchor, each with an entry for every task and both versions
TASKS = ("Hopper", "Walker2d", "HalfCheetah", "Ant")
BENCHMARK_ALGOS = ("gae_reinforce_tuned", "reinforce_tuned", "ppo_zoo")
# The small tasks of every file, for a first run in seconds: Pendulum-v1 (Box actions) everywhere, CartPole-v1
# (Discrete) for our on-policy classes (SAC and DDPG take Box actions only; ppo_zoo: its file says why not)
SMALL_TASKS = ("Pendulum-v1", "CartPole-v1")


def small_tasks(algo):
    return {"Pendulum-v1", "CartPole-v1"} if REGISTRY[algo].family == POLICY_GRADIENT else {"Pendulum-v1"}


def test_every_algorithm_has_a_file_with_hopper_and_other_mujoco_entries():
    for algo in REPORT_ALGOS:
        env_ids = set(yaml.safe_load((config_dir() / f"{algo}.yml").read_text()))
        assert {"Hopper-v4", "Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "Ant-v5"} <= env_ids, algo
    for algo in set(TUNED_ALGOS) - set(BENCHMARK_ALGOS) - {"sac_tuned"}:  # tuned on Hopper only (and the small tasks)
        env_ids = set(yaml.safe_load((config_dir() / f"{algo}.yml").read_text()))
        assert env_ids == {"Hopper-v4", "Hopper-v5", *small_tasks(algo)}, algo


@pytest.mark.parametrize("algo", ALGOS)
def test_every_file_has_the_small_tasks_its_actions_allow(algo):
    env_ids = set(yaml.safe_load(config_path(algo).read_text()))
    assert env_ids & set(SMALL_TASKS) == small_tasks(algo)
    if "CartPole-v1" not in env_ids and algo != "ppo_zoo":  # a class of Box actions only
        with pytest.raises((ValueError, AssertionError), match=r"not supported by|only supports"):
            REGISTRY[algo].algo_class("MlpPolicy", "CartPole-v1", buffer_size=100)


@pytest.mark.parametrize("algo", REPORT_ALGOS)
@pytest.mark.parametrize("env_id", SMALL_TASKS)
def test_a_small_task_entry_is_the_report_entry_with_its_own_budget(algo, env_id):
    data = yaml.safe_load(config_path(algo).read_text())
    if env_id not in small_tasks(algo):
        assert env_id not in data
        return
    small, hopper = dict(data[env_id]), dict(data["Hopper-v4"])
    assert small.pop("n_timesteps") <= 50_000 < hopper.pop("n_timesteps")
    assert small == hopper  # the report's settings: only the budget is the task's


@pytest.mark.parametrize("algo", [*BENCHMARK_ALGOS, "sac_tuned", "ddpg_zoo"])
def test_a_benchmark_entry_covers_every_task_and_v5_reuses_v4(algo):
    data = yaml.safe_load(config_path(algo).read_text())
    assert set(data) - set(SMALL_TASKS) == {f"{task}-{version}" for task in TASKS for version in ("v4", "v5")}
    for task in TASKS:
        assert data[f"{task}-v5"] == data[f"{task}-v4"], task


@pytest.mark.parametrize("algo", BENCHMARK_ALGOS)
@pytest.mark.parametrize("task", TASKS[1:])
def test_a_benchmark_entry_trains_a_few_hundred_steps(algo, task):
    entry = load_entry(algo, f"{task}-v4")
    model = entry.make_model(seed=0).learn(300)
    assert model.num_timesteps >= 300 and isinstance(model, REGISTRY[algo].algo_class)
    # Every benchmark entry normalizes (VecNormalize); its statistics moved with the steps taken
    vec_normalize = model.get_vec_normalize_env()
    assert isinstance(vec_normalize, VecNormalize) and vec_normalize.obs_rms.count > 300
    if algo == "reinforce_tuned":  # still REINFORCE on every task: complete episodes of one env
        assert model.n_steps is None and model.env.num_envs == 1


@pytest.mark.parametrize(("algo", "cls"), [("ppo_zoo", PPO), ("ddpg_zoo", DDPG)])
def test_an_rl_zoo3_entry_is_rl_zoo3s_own(algo, cls):
    rl_zoo3 = pytest.importorskip("rl_zoo3")
    if rl_zoo3.__version__ != "2.9.2":
        pytest.skip(f"zoo_configs/{algo}.yml copies rl_zoo3 2.9.2; installed is {rl_zoo3.__version__}")
    theirs = yaml.safe_load((Path(rl_zoo3.__file__).parent / "hyperparams" / f"{cls.__name__.lower()}.yml").read_text())
    ours = yaml.safe_load(config_path(algo).read_text())
    for env_id in [f"{task}-v4" for task in TASKS] + ["Pendulum-v1"]:
        assert ours[env_id] == theirs[env_id], env_id
    assert REGISTRY[algo].algo_class is cls and REGISTRY[algo].family == SB3_BASELINE


def test_the_crossq_anchor_is_rl_zoo3s_own_entry_on_sbx():
    """crossq_zoo (issue 47's anchor) copies rl_zoo3 2.9.2's crossq.yml, trains SBX's CrossQ, says CrossQ, not SAC,
    and is an entry of its own (load_entry, train) that the rl_zoo3 plugin leaves to rl_zoo3's own crossq."""
    sbx = pytest.importorskip("sbx")
    rl_zoo3 = pytest.importorskip("rl_zoo3")
    record = REGISTRY["crossq_zoo"]
    assert record.algo_class is sbx.CrossQ and "CrossQ" in record.label and "SAC" not in record.label
    assert "crossq_zoo" in registry.ENTRY_NAMES and "crossq_zoo" in registry.TRAIN_NAMES
    assert "crossq_zoo" not in registry.CONFIG_NAMES
    from sb3_hopper.experiments.protocol import ROWS, parse_rows

    assert parse_rows(["crossq_zoo"]) == ("crossq_zoo",) and "sac_tuned_sbx" not in ROWS  # a reproduce row
    if rl_zoo3.__version__ == "2.9.2":
        theirs = yaml.safe_load((Path(rl_zoo3.__file__).parent / "hyperparams" / "crossq.yml").read_text())
        ours = yaml.safe_load(config_path("crossq_zoo").read_text())
        for env_id in [f"{task}-v4" for task in TASKS] + ["Pendulum-v1"]:
            assert ours[env_id] == theirs[env_id], env_id
    entry = load_entry("crossq_zoo", "Hopper-v4")
    assert entry.hyperparams["policy_kwargs"]["net_arch"] == {"pi": [256, 256], "qf": [2048, 2048]}
    # Built, not trained: JAX compiles its update for most of a minute (`sb3-hopper train crossq_zoo --env Pendulum-v1`
    # trains it)
    model = load_entry("crossq_zoo", "Pendulum-v1", overrides={"buffer_size": 1000}).make_model(seed=0)
    assert isinstance(model, sbx.CrossQ) and model.policy_delay == 2 and model.learning_rate == 1e-3


def test_a_record_of_an_extras_class_names_the_extra_when_it_is_missing(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "sbx", None)  # import sbx raises ImportError
    with pytest.raises(ImportError, match=r"the crossq_zoo entry needs sbx: pip install \"sb3-hopper\[jax\]\""):
        REGISTRY["crossq_zoo"].algo_class  # noqa: B018


def test_the_ddpg_row_explores_with_rl_zoo3s_noise_and_is_an_extra_row():
    from sb3_hopper.experiments import EXTRA_ROWS

    assert EXTRA_ROWS == ("a2c", "ppo", "td3", "ddpg_zoo") and "DDPG" in REGISTRY["ddpg_zoo"].label
    entry = load_entry("ddpg_zoo", "Hopper-v4", overrides={"buffer_size": 1000, "learning_starts": 100})
    assert entry.hyperparams["noise_type"] == "normal" and entry.hyperparams["noise_std"] == 0.1
    model = entry.make_model(seed=0).learn(150)
    assert isinstance(model, DDPG) and model.num_timesteps == 150 and model.batch_size == 256
    # rl_zoo3's noise_type / noise_std made SB3's action noise, one std an action dimension
    assert isinstance(model.action_noise, NormalActionNoise) and list(model.action_noise._sigma) == [0.1] * 3
    assert model.actor.mu[0].out_features == 400 and model.learning_starts == 100


@pytest.mark.parametrize(("overrides", "message"), [
    ({"noise_type": "uniform"}, r"noise_type='uniform' is invalid: accepted are normal, ornstein-uhlenbeck"),
    ({"noise_std": -1}, r"noise_std=-1 is invalid: expected a number > 0"),
    ({"noise_std": "0.1"}, r"noise_std='0.1' is invalid"),
    ({"noise_type": None}, r"noise_std=0.1 is given without a noise_type"),
])  # fmt: skip
def test_a_bad_noise_key_fails_at_load(overrides, message):
    with pytest.raises(ConfigError, match=message):
        load_entry("ddpg_zoo", "Pendulum-v1", overrides=overrides)
    # A class without action noise (ours, on-policy) refuses the key by name
    with pytest.raises(ConfigError, match=r"noise_type='normal' is invalid: Reinforce takes no action_noise"):
        load_entry("reinforce", "Pendulum-v1", overrides={"noise_type": "normal", "noise_std": 0.1})


@pytest.mark.parametrize("algo", TUNED_ALGOS)
def test_tuned_entry_trains_its_report_algorithm_and_differs_from_the_report(algo):
    report_name = REGISTRY[algo].derives_from
    tuned, report = load_entry(algo, "Hopper-v4"), load_entry(report_name, "Hopper-v4")
    assert REGISTRY[algo].algo_class is REGISTRY[report_name].algo_class
    assert tuned.hyperparams.get("online") == report.hyperparams.get("online")  # the same variant
    assert tuned.raw != report.raw
    if REGISTRY[algo].family == SAC:  # SAC's entry: the report's, without normalization (test_the_tuned_sac_*)
        return
    # Tuned policy-gradient entries normalize; the statistics are part of what the entry trains
    model = tuned.make_model(seed=0)
    assert isinstance(model.get_vec_normalize_env(), VecNormalize) and model.env.num_envs == tuned.n_envs


@pytest.mark.parametrize("engine", ["sb3", "sbx"])
def test_the_tuned_sac_trains_a_few_hundred_steps_on_both_engines(engine):
    if engine == "sbx":
        pytest.importorskip("sbx")
    # The entry's schedule on a short budget: random actions, then one gradient step of 256 after every env step
    entry = load_entry("sac_tuned", "Hopper-v4", overrides={"buffer_size": 1000, "start_steps": 200,
                                                            "learning_starts": 200}, engine=engine)  # fmt: skip
    model = entry.make_model(options=RunOptions(engine=engine), seed=0).learn(300)
    assert isinstance(model, REGISTRY[f"sac_tuned{'' if engine == 'sb3' else '_sbx'}"].algo_class)
    assert model.backend == engine and model.num_timesteps == 300 and model._n_updates == 100
    assert model.batch_size == 256 and model.lr_schedule(1.0) == pytest.approx(1e-3)
    assert model.get_vec_normalize_env() is None and model.env.num_envs == 1


@pytest.mark.parametrize(("algo", "env_id"), ENTRIES)
def test_entry_loads_and_constructs(algo, env_id):
    off_policy = issubclass(REGISTRY[algo].algo_class, OffPolicyAlgorithm)
    entry = load_entry(algo, env_id, overrides={"buffer_size": 1000} if off_policy else None)
    model = entry.make_model(seed=0)
    assert isinstance(model, REGISTRY[algo].algo_class)
    assert model.env.num_envs == entry.n_envs
    if env_id in SMALL_TASKS:  # a budget of seconds (rl_zoo3's own for its PPO entry)
        assert entry.n_timesteps <= 100_000
        return
    # The report's budget, but for the entry tuned for 1M-step runs (docs/results/stability.md) and rl_zoo3's
    assert entry.n_timesteps == (1_000_000 if algo in ("gae_reinforce_tuned", "ppo_zoo", "ddpg_zoo") else 100_000)


@pytest.mark.parametrize("algo", REPORT_ALGOS)
@pytest.mark.parametrize("env_id", ["Hopper-v4", "Hopper-v5"])
def test_report_entry_matches_the_class_defaults(algo, env_id):
    entry = load_entry(algo, env_id)
    defaults = inspect.signature(REGISTRY[algo].algo_class).parameters
    for key, value in entry.hyperparams.items():
        if key == "policy_kwargs":
            assert value == {"net_arch": [256, 256]}  # ReportSAC's default
        elif key == "online":
            assert value == (algo == "one_step_ac_online")
        elif key == "ent_coef":
            assert value == ("auto" if algo == "sac_auto" else 0.3)
        else:
            assert defaults[key].default == value, key


def test_variants_differ_by_their_entries():
    assert load_entry("one_step_ac_online", "Hopper-v4").make_model().online
    assert not load_entry("one_step_ac", "Hopper-v4").make_model().online
    fixed = load_entry("sac_fixed", "Hopper-v4", overrides={"buffer_size": 1000}).make_model()
    assert fixed.ent_coef_optimizer is None and fixed.ent_coef_tensor.item() == pytest.approx(0.3)


def write(tmp_path, text):
    path = tmp_path / "config.yml"
    path.write_text(text)
    return path


def test_zoo_keys(tmp_path):
    path = write(
        tmp_path,
        """
CartPole-v1:
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  n_envs: 4
  n_steps: 32
  normalize: "dict(norm_obs=True, norm_reward=False)"
  frame_stack: 2
  env_wrapper:
    - gymnasium.wrappers.TimeLimit: {max_episode_steps: 50}
  callback: stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes
  env_kwargs: {sutton_barto_reward: true}
  learning_rate: lin_1e-3
  critic_learning_rate: !!float 2e-3
  policy_kwargs: "dict(net_arch=dict(pi=[32], vf=[16]), activation_fn=nn.ReLU, optimizer_class=th.optim.AdamW)"
""",
    )
    with pytest.raises(TypeError):  # StopTrainingOnMaxEpisodes needs max_episodes: the callback is built as given
        load_entry("reinforce", "CartPole-v1", path).make_callbacks()
    entry = load_entry("reinforce", "CartPole-v1", path, overrides={"callback": None})
    assert entry.n_timesteps == 20_000 and entry.n_envs == 4 and entry.frame_stack == 2
    assert entry.normalize == {"norm_obs": True, "norm_reward": False}
    assert isinstance(entry.hyperparams["learning_rate"], LinearSchedule)
    assert entry.hyperparams["learning_rate"](0.5) == pytest.approx(5e-4)
    env = entry.make_env(seed=0)
    assert isinstance(env, VecNormalize) and isinstance(env.venv, VecFrameStack) and env.num_envs == 4
    assert env.observation_space.shape == (8,)
    assert env.get_attr("_max_episode_steps") == [50] * 4  # the configured TimeLimit, outside gym.make's
    assert env.get_attr("_sutton_barto_reward") == [True] * 4
    model = entry.make_model(env, seed=0)
    assert model.lr_schedule(0.5) == pytest.approx(5e-4) and model.critic_lr_schedule(1.0) == pytest.approx(2e-3)
    assert model.policy.activation_fn is th.nn.ReLU and isinstance(model.policy.optimizer, th.optim.AdamW)
    assert model.policy.mlp_extractor.value_net[0].out_features == 16


BAD = {
    "no entry": ("Pendulum-v1:\n  n_timesteps: 100\n", "Hopper-v4",
                 r"no entry for 'Hopper-v4' .*available entries are Pendulum-v1"),
    "unknown key": ("Hopper-v4:\n  n_timesteps: 100\n  n_critic_update: 3\n", "Hopper-v4",
                    r"unknown hyperparameter 'n_critic_update' for Reinforce \(did you mean 'n_critic_updates'\?\)"),
    "string number": ("Hopper-v4:\n  n_timesteps: 100\n  critic_learning_rate: 1e-3\n", "Hopper-v4",
                      r"critic_learning_rate='1e-3' is a string where a number belongs: write !!float 1e-3"),
    "bad schedule": ("Hopper-v4:\n  n_timesteps: 100\n  learning_rate: cos_1e-3\n", "Hopper-v4",
                     r"'cos_1e-3' is a string where a number or a schedule 'lin_<value>' belongs"),
    "malformed policy_kwargs": ("Hopper-v4:\n  n_timesteps: 100\n  policy_kwargs: 'dict(net_arch=[64, 64]'\n", "Hopper-v4",
                                r"policy_kwargs=.* is malformed"),
    "code in policy_kwargs": ("Hopper-v4:\n  n_timesteps: 100\n  policy_kwargs: \"dict(x=__import__('os').system('true'))\"\n",
                              "Hopper-v4", r"is not allowed in"),
    "missing budget": ("Hopper-v4:\n  policy: MlpPolicy\n", "Hopper-v4", "n_timesteps is missing"),
    "untrusted wrapper": ("Hopper-v4:\n  n_timesteps: 100\n  env_wrapper: no_such_module.Wrapper\n", "Hopper-v4",
                          "not from a trusted package"),
    "missing wrapper": ("Hopper-v4:\n  n_timesteps: 100\n  env_wrapper: gymnasium.wrappers.NoSuchWrapper\n", "Hopper-v4",
                        "cannot import"),
}  # fmt: skip


@pytest.mark.parametrize("case", BAD)
def test_bad_config_fails_before_any_env(case, tmp_path, monkeypatch):
    text, env_id, message = BAD[case]
    import sb3_hopper.configs as configs

    monkeypatch.setattr(configs, "make_vec_env", lambda *a, **k: pytest.fail("an env was built"))
    with pytest.raises(ConfigError, match=message):
        load_entry("reinforce", env_id, write(tmp_path, text))


def test_unknown_algorithm_suggests():
    with pytest.raises(ConfigError, match=r"unknown algorithm 'reinfroce'.* Did you mean 'reinforce'\?"):
        load_entry("reinfroce", "Hopper-v4")


def test_parse_kwargs_never_executes():
    assert parse_kwargs("dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)") == {
        "net_arch": [64, 64], "activation_fn": th.nn.Tanh, "log_std_init": -0.5,
    }  # fmt: skip
    assert parse_kwargs({"activation_fn": "nn.ReLU"}) == {"activation_fn": th.nn.ReLU}
    for text in ["exec('1')", "dict(a=open('x'))", "os.system", "[1, 2]", "lambda: 1"]:
        with pytest.raises(ConfigError):
            parse_kwargs(text)


def test_classes_in_registry():
    assert REGISTRY["reinforce"].algo_class is Reinforce and REGISTRY["gae_reinforce"].algo_class is GAEReinforce
    assert REGISTRY["one_step_ac_online"].algo_class is OneStepActorCritic
    assert REGISTRY["sac_fixed"].algo_class is ReportSAC


def test_tuned_reinforce_is_monte_carlo_on_complete_episodes():
    # REINFORCE's defining property: the return of complete episodes, never a window bootstrapped at a cut
    entry = load_entry("reinforce_tuned", "Hopper-v4")
    model = entry.make_model(seed=0)
    assert model.n_steps is None and model.n_episodes == 4 and model.env.num_envs == 1
    assert "complete episodes" in REGISTRY["reinforce_tuned"].label
    windowed = load_entry("reinforce_nstep_tuned", "Hopper-v4").make_model(seed=0)
    assert windowed.n_steps == 32 and "n-step actor-critic" in REGISTRY["reinforce_nstep_tuned"].label
    assert REGISTRY["reinforce_nstep_tuned"].report is None  # not set beside the report's REINFORCE


@pytest.mark.parametrize(("value", "message"), [
    ("{os.system: {command: 'touch PWNED'}}", r"'os.system' is not from a trusted package"),
    ("builtins.eval", r"'builtins.eval' is not from a trusted package"),
    ("stable_baselines3.common.vec_env.DummyVecEnv", r"is not a stable_baselines3.common.callbacks.BaseCallback subclass"),
    # env_util is not a module of wrappers or callbacks: refused before it is imported
    ("stable_baselines3.common.env_util.make_vec_env", r"is not from a trusted package or module"),
    ("{stable_baselines3.common.callbacks.CheckpointCallback: 5}", r"expected a mapping of keywords"),
    ("[3]", r"callback=3 is malformed"),
    ("NoDots", r"is not an import path"),
])  # fmt: skip
def test_a_config_names_only_trusted_classes_of_the_right_kind(value, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, f"Hopper-v4:\n  n_timesteps: 100\n  callback: {value}\n")
    with pytest.raises(ConfigError, match=message):
        load_entry("reinforce", "Hopper-v4", path)
    assert not (tmp_path / "PWNED").exists()  # nothing was called


def test_a_wrapper_must_be_a_gymnasium_wrapper_and_trust_is_explicit(tmp_path):
    # A function of gymnasium.wrappers.utils (gymnasium.make itself is outside the wrapper modules: not even imported)
    path = write(tmp_path, "Hopper-v4:\n  n_timesteps: 100\n  env_wrapper: gymnasium.wrappers.utils.create_zero_array\n")
    with pytest.raises(ConfigError, match=r"'gymnasium.wrappers.utils.create_zero_array' is not a gymnasium.core.Wrapper"):
        load_entry("reinforce", "Hopper-v4", path)
    # A test module's callback: refused by default, accepted once its package is trusted
    path = write(tmp_path, "Hopper-v4:\n  n_timesteps: 100\n  callback: envs.InterruptAt\n")
    with pytest.raises(ConfigError, match=r"--trust envs"):
        load_entry("reinforce", "Hopper-v4", path)
    (callback,) = load_entry("reinforce", "Hopper-v4", path, trusted=["envs"]).make_callbacks()
    assert type(callback).__name__ == "InterruptAt"


def test_a_linear_schedule_ends_at_zero_when_the_last_rollout_goes_past_the_budget():
    # 4 rollouts of 32 steps for a budget of 100: SB3 gives the last update a progress remaining of 1 - 128/100 < 0,
    # which rl_zoo3's schedule makes a negative learning rate (a step up the loss)
    from sb3_hopper import GAEReinforce

    assert LinearSchedule(1e-3)(-0.28) == 0.0 and LinearSchedule(1e-3)(0.25) == pytest.approx(2.5e-4)
    model = GAEReinforce("MlpPolicy", "Pendulum-v1", n_steps=32, learning_rate=LinearSchedule(1e-3),
                         critic_learning_rate=LinearSchedule(2e-3), seed=0)  # fmt: skip
    model.learn(100)
    assert model.num_timesteps == 128 and model._current_progress_remaining < 0
    for optimizer in (model.policy.optimizer, model.critic_optimizer):
        assert [group["lr"] for group in optimizer.param_groups] == [0.0]
