"""Every observation space SB3 preprocesses, with Box and Discrete actions, and several envs in every mode."""

import itertools

import numpy as np
import pytest
import torch as th
from envs import CountingEnv, SpaceEnv
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.torch_layers import CombinedExtractor, FlattenExtractor, NatureCNN
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce
from sb3_hopper.common.buffers import PGDictRolloutBuffer, PGRolloutBuffer

# (class, kwargs) of the four report's algorithms, with their defaults
ALGOS = [
    pytest.param(Reinforce, {}, id="reinforce"),
    pytest.param(GAEReinforce, {}, id="gae_reinforce"),
    pytest.param(OneStepActorCritic, {}, id="one_step_ac"),
    pytest.param(OneStepActorCritic, {"online": True}, id="one_step_ac_online"),
]

IMAGE = spaces.Box(0, 255, shape=(36, 36, 3), dtype=np.uint8)
OBSERVATION_SPACES = {
    "box": spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32),
    "discrete": spaces.Discrete(5),
    "multi_discrete": spaces.MultiDiscrete([3, 4]),
    "multi_binary": spaces.MultiBinary(4),
    "image": IMAGE,
    "dict": spaces.Dict({"vec": spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32), "cat": spaces.Discrete(3)}),
    "dict_image": spaces.Dict({"img": IMAGE, "vec": spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)}),
}
ACTION_SPACES = {"box": spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32), "discrete": spaces.Discrete(3)}


def policy_for(observation_space: spaces.Space) -> str:
    """The SB3 alias a user picks for a space."""
    if isinstance(observation_space, spaces.Dict):
        return "MultiInputPolicy"
    return "CnnPolicy" if observation_space is IMAGE else "MlpPolicy"


def space_env(obs: str, action: str, n_envs: int = 1) -> DummyVecEnv:
    env = make_vec_env(SpaceEnv, n_envs=n_envs, seed=0, env_kwargs={"observation_space": OBSERVATION_SPACES[obs],
                       "action_space": ACTION_SPACES[action]})  # fmt: skip
    return env  # type: ignore[return-value]


def parameters(model) -> list[th.Tensor]:
    return [param.detach().clone() for param in model.policy.parameters()]


@pytest.mark.parametrize("action", ACTION_SPACES)
@pytest.mark.parametrize("obs", OBSERVATION_SPACES)
def test_every_observation_space_trains_and_predicts(obs, action):
    """Each alias builds on its space (NatureCNN, CombinedExtractor, the Dict buffer), trains and predicts."""
    for cls, kwargs in [(GAEReinforce, {}), (OneStepActorCritic, {"online": True})]:
        model = cls(policy_for(OBSERVATION_SPACES[obs]), space_env(obs, action, n_envs=2), seed=0, **kwargs)
        extractor = {"image": NatureCNN, "dict": CombinedExtractor, "dict_image": CombinedExtractor}.get(obs, FlattenExtractor)
        assert type(model.policy.pi_features_extractor) is extractor
        assert isinstance(model.rollout_buffer, PGDictRolloutBuffer) == obs.startswith("dict")
        before = parameters(model)
        model.learn(48)
        assert model._n_updates > 0
        assert any(not th.equal(a, b) for a, b in zip(before, parameters(model), strict=True))
        observation = model.env.reset()
        actions, _ = model.predict(observation, deterministic=True)
        assert model.action_space.contains(actions[0] if action == "discrete" else np.clip(actions[0], -1, 1))


@pytest.mark.parametrize("action", ACTION_SPACES)
@pytest.mark.parametrize("obs", OBSERVATION_SPACES)
def test_the_online_numpy_update_agrees_with_torch_on_every_space(obs, action):
    """The NumPy online update runs for a Box observation only and hands the others to torch: the parameters after
    the same online steps agree with torch's path on every space (a Discrete observation crashed the NumPy path)."""
    runs = []
    for numpy_update in (True, False):
        model = OneStepActorCritic(policy_for(OBSERVATION_SPACES[obs]), space_env(obs, action), online=True, seed=3)
        model.numpy_update = numpy_update
        model.learn(40)
        runs.append((model, parameters(model)))
    (numpy_model, numpy_params), (_, torch_params) = runs
    engine = numpy_model.numpy_engine()
    assert (engine is not None) == (obs == "box" and action == "box")
    for a, b in zip(numpy_params, torch_params, strict=True):
        assert th.allclose(a, b, atol=1e-5, rtol=1e-4)


def test_the_state_dependent_std_reads_the_features():
    """With a CNN, the std head is a linear function of the CNN's features (its input size), not of the pixels."""
    model = GAEReinforce("CnnPolicy", space_env("image", "box"), seed=0)
    policy = model.policy
    assert policy.state_dependent_std
    assert policy.log_std_net.in_features == policy.pi_features_extractor.features_dim
    with th.no_grad():
        policy.log_std_net.weight.normal_()
        observation = obs_as_tensor(model.env.reset(), model.device)
        features = BaseModel.extract_features(policy, observation, policy.pi_features_extractor)
        expected = th.exp(policy.log_std_net(features).clamp(*policy._log_std_bounds))
        assert th.allclose(policy.get_distribution(observation).distribution.stddev, expected)


def episode_blocks(buffer: PGRolloutBuffer) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The (observations, episode steps, returns) of each episode in a one-column buffer."""
    starts = [*np.flatnonzero(buffer.episode_starts[: buffer.pos, 0]).tolist(), buffer.pos]
    return [
        (buffer.observations[a:b, 0, 0], buffer.episode_steps[a:b, 0], buffer.returns[a:b, 0])
        for a, b in itertools.pairwise(starts)
    ]


def test_episode_mode_with_several_envs_updates_on_complete_episodes_and_carries_the_others():
    """Three envs of episode lengths 3, 5 and 4 and two episodes an update: the first rollout ends at step 4 with
    the episodes of env 0 (3 steps) and env 2 (4 steps), whole; env 1's 4 steps so far go on into the second, which
    ends at step 6 with its episode (5 steps, the 4 carried ones first) and env 0's second. Each block is one
    episode from its first step, with the Monte-Carlo returns of the closed form."""
    gamma = 0.9
    env = DummyVecEnv([lambda length=length: CountingEnv(length) for length in (3, 5, 4)])
    model = Reinforce("MlpPolicy", env, n_episodes=2, gamma=gamma, seed=0)
    _, callback = model._setup_learn(100, None)
    lengths = []
    for timesteps in (12, 18):
        assert model.collect_rollouts(model.env, callback, model.rollout_buffer, 0)
        assert model.num_timesteps == timesteps
        blocks = episode_blocks(model.rollout_buffer)
        lengths.append([len(steps) for _, steps, _ in blocks])
        for observations, steps, returns in blocks:
            length = len(steps)
            np.testing.assert_array_equal(steps, np.arange(length))
            np.testing.assert_array_equal(observations, np.arange(length))  # CountingEnv observes t
            expected = [sum(gamma ** (k - t) * (k + 1) for k in range(t, length)) for t in range(length)]
            np.testing.assert_allclose(returns, expected, rtol=1e-5)
    assert lengths == [[3, 4], [5, 3]]


@pytest.mark.parametrize(("cls", "kwargs"), ALGOS)
def test_each_class_with_its_defaults_trains_on_several_pendulums(cls, kwargs):
    """SB3's first example, make_vec_env(..., n_envs=4), with each class's defaults: 4 episodes of 200 steps an
    update in episode mode (they end together), one update a step online."""
    model = cls("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=4, seed=0), seed=0, **kwargs)
    before = parameters(model)
    model.learn(1600)
    assert model._n_updates == (400 if kwargs.get("online") else 2)
    assert any(not th.equal(a, b) for a, b in zip(before, parameters(model), strict=True))


def test_subproc_vec_env_gives_the_dummy_vec_envs_run():
    """The same seeds through SubprocVecEnv and DummyVecEnv: the same updates, the same parameters, for each class."""
    envs = {
        vec_env_cls: make_vec_env(CountingEnv, n_envs=2, seed=0, vec_env_cls=vec_env_cls, env_kwargs={"episode_length": 7})
        for vec_env_cls in (DummyVecEnv, SubprocVecEnv)
    }
    for param in ALGOS:
        cls, kwargs = param.values
        runs = []
        for env in envs.values():
            env.seed(0)
            model = cls("MlpPolicy", env, seed=0, **kwargs)
            model.learn(70)
            runs.append(parameters(model))
        for a, b in zip(*runs, strict=True):
            assert th.equal(a, b), param.id
    for env in envs.values():
        env.close()


def test_rollout_buffer_class_and_kwargs_are_taken_as_sb3_takes_them():
    class Tagged(PGRolloutBuffer):
        def __init__(self, *args, tag=None, **kwargs):
            super().__init__(*args, **kwargs)
            self.tag = tag

    model = Reinforce("MlpPolicy", space_env("box", "box"), rollout_buffer_class=Tagged, rollout_buffer_kwargs={"tag": 7})
    assert type(model.rollout_buffer) is Tagged and model.rollout_buffer.tag == 7
    with pytest.raises(ValueError, match=r"rollout_buffer_class=.*RolloutBuffer.*accepted are None"):
        Reinforce("MlpPolicy", space_env("box", "box"), rollout_buffer_class=RolloutBuffer)
    with pytest.raises(ValueError, match=r"rollout_buffer_class=PGRolloutBuffer is invalid for the observation space Dict"):
        Reinforce("MultiInputPolicy", space_env("dict", "box"), rollout_buffer_class=PGRolloutBuffer)
    with pytest.raises(ValueError, match=r"rollout_buffer_kwargs has gamma"):
        Reinforce("MlpPolicy", space_env("box", "box"), rollout_buffer_kwargs={"gamma": 0.5})


@pytest.mark.parametrize(
    ("cls", "argument", "value", "reason"),
    [
        (Reinforce, "vf_coef", 0.5, "the critic has its own optimizer"),
        (GAEReinforce, "use_sde", True, "there is no gSDE"),
        (GAEReinforce, "clip_range", 0.2, "no clipped objective"),
        (Reinforce, "gae_lambda", 0.95, "GAEReinforce takes gae_lambda"),
        (OneStepActorCritic, "n_steps", 5, r"Reinforce\(n_steps=...\)"),
        (OneStepActorCritic, "use_rms_prop", True, "optimizer_class"),
    ],
)
def test_sb3_arguments_that_do_not_apply_are_refused_with_the_reason(cls, argument, value, reason):
    with pytest.raises(ValueError, match=rf"{argument}={value} is not taken by {cls.__name__}: .*{reason}"):
        cls("MlpPolicy", "Pendulum-v1", **{argument: value})


def test_gsde_off_is_taken_and_an_unknown_argument_is_a_type_error():
    model = GAEReinforce("MlpPolicy", "Pendulum-v1", use_sde=False, sde_sample_freq=-1)
    assert not model.use_sde
    with pytest.raises(TypeError, match="unexpected keyword argument 'n_stpes'"):
        GAEReinforce("MlpPolicy", "Pendulum-v1", n_stpes=5)


def test_online_logging_writes_about_as_many_tables_as_a2c(capsys):
    """A2C with its defaults writes a table every 500 steps: the online actor-critic's default log_interval too
    (it wrote one every 10 steps, 100 tables in 1000)."""
    OneStepActorCritic("MlpPolicy", "Pendulum-v1", online=True, verbose=1, seed=0).learn(1000)
    assert capsys.readouterr().out.count("total_timesteps") == 2


@pytest.mark.parametrize("obs", ["image", "dict", "dict_image", "discrete"])
def test_save_load_keeps_the_policy_of_every_alias(obs, tmp_path):
    """A CnnPolicy / MultiInputPolicy model saved and loaded predicts what it predicted (its own extractors, the
    Dict buffer rebuilt by _setup_model)."""
    model = GAEReinforce(policy_for(OBSERVATION_SPACES[obs]), space_env(obs, "box"), seed=0).learn(16)
    observation = model.env.reset()
    actions, _ = model.predict(observation, deterministic=True)
    model.save(tmp_path / "model")
    loaded = GAEReinforce.load(tmp_path / "model", env=space_env(obs, "box"))
    assert type(loaded.policy) is type(model.policy) and type(loaded.rollout_buffer) is type(model.rollout_buffer)
    np.testing.assert_allclose(loaded.predict(observation, deterministic=True)[0], actions, rtol=1e-6)
    loaded.learn(16)
