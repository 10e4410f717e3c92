"""The report's SAC: start steps apart from the first update, fixed vs auto alpha, save/load."""

import numpy as np
import pytest
import torch as th
from helpers import counting_random_actions
from stable_baselines3 import SAC

from sb3_hopper import FIXED_ALPHA, ReportSAC

SMALL = dict(batch_size=64, policy_kwargs=dict(net_arch=[32, 32]), seed=0)


def test_report_defaults():
    model = ReportSAC("MlpPolicy", "Pendulum-v1")
    assert (model.buffer_size, model.batch_size, model.tau, model.gamma) == (1_000_000, 512, 0.005, 0.99)
    assert (model.start_steps, model.learning_starts, model.gradient_steps) == (1000, 500, 50)
    assert model.train_freq.frequency == 50 and model.train_freq.unit.value == "step"
    assert model.policy.net_arch == [256, 256]
    hidden = [layer.out_features for layer in model.policy.critic.q_networks[0] if isinstance(layer, th.nn.Linear)]
    assert model.policy.actor.net_arch == [256, 256] and hidden == [256, 256, 1]
    assert model.lr_schedule(1.0) == 3e-4
    assert model.ent_coef_optimizer is not None  # auto-tuned alpha by default


def test_random_actions_and_first_update_are_separate():
    model = ReportSAC("MlpPolicy", "Pendulum-v1", **SMALL)
    random_actions = counting_random_actions(model)
    model.learn(500)
    assert model._n_updates == 0 and len(random_actions) == 500
    model.learn(50, reset_num_timesteps=False)
    # more than learning_starts steps collected: the first 50 gradient steps, still acting at random
    assert model._n_updates == 50 and len(random_actions) == 550
    model.learn(650, reset_num_timesteps=False)
    # random actions stop at start_steps=1000; 50 gradient steps every 50 steps from step 550 to 1200
    assert len(random_actions) == 1000
    assert model._n_updates == 50 * 14


def test_sb3_sac_ties_them_together():
    # SB3's SAC with learning_starts=500 acts at random exactly until its first update
    model = SAC("MlpPolicy", "Pendulum-v1", learning_starts=500, train_freq=50, gradient_steps=50, **SMALL)
    random_actions = counting_random_actions(model)
    model.learn(1000)
    assert len(random_actions) == 500


def test_fixed_alpha_stays_fixed():
    model = ReportSAC("MlpPolicy", "Pendulum-v1", ent_coef=FIXED_ALPHA, start_steps=100, learning_starts=100, **SMALL)
    assert model.ent_coef_optimizer is None
    model.learn(300)
    assert model._n_updates > 0
    assert model.ent_coef_tensor.item() == pytest.approx(0.3)


def test_auto_alpha_is_tuned():
    model = ReportSAC("MlpPolicy", "Pendulum-v1", start_steps=100, learning_starts=100, **SMALL)
    before = model.log_ent_coef.item()
    model.learn(300)
    assert model.log_ent_coef.item() != before


@pytest.mark.parametrize(("name", "value", "message"), [
    ("start_steps", -1, r"start_steps=-1 .*>= 0"),
    ("ent_coef", "fixed", r"ent_coef='fixed' .*'auto'"),
    ("ent_coef", 0.0, r"ent_coef=0.0 .*positive"),
])  # fmt: skip
def test_bad_arguments(name, value, message):
    with pytest.raises(ValueError, match=message):
        ReportSAC("MlpPolicy", "Pendulum-v1", **{name: value})


def test_any_argument_overrides():
    model = ReportSAC("MlpPolicy", "Pendulum-v1", buffer_size=5000, target_update_interval=2, policy_kwargs=dict(net_arch=[8]))
    assert model.buffer_size == 5000 and model.target_update_interval == 2
    assert model.policy.actor.net_arch == [8]


def test_save_load_with_replay_buffer_continues(tmp_path):
    model = ReportSAC("MlpPolicy", "Pendulum-v1", ent_coef=FIXED_ALPHA, start_steps=200, learning_starts=100, **SMALL)
    model.learn(300)
    model.save(tmp_path / "sac")
    model.save_replay_buffer(tmp_path / "buffer")
    loaded = ReportSAC.load(tmp_path / "sac", env=model.get_env())
    loaded.load_replay_buffer(tmp_path / "buffer")
    assert loaded.replay_buffer.size() == model.replay_buffer.size() == 300
    assert (loaded.start_steps, loaded.learning_starts, loaded.ent_coef_tensor.item()) == (200, 100, pytest.approx(0.3))
    obs = np.zeros((1, 3), dtype=np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    for (name, a), b in zip(model.policy.state_dict().items(), loaded.policy.state_dict().values(), strict=True):
        assert th.equal(a, b), name
    updates = loaded._n_updates
    loaded.learn(100, reset_num_timesteps=False)
    assert loaded._n_updates > updates and loaded.num_timesteps == 400


def test_with_start_steps_equal_to_learning_starts_it_is_sb3_sac():
    # The subclass changes nothing but the end of the random phase: same seed, same parameters
    common = dict(learning_starts=100, train_freq=20, gradient_steps=5, **SMALL)
    ours = ReportSAC("MlpPolicy", "Pendulum-v1", start_steps=100, **common).learn(300)
    theirs = SAC("MlpPolicy", "Pendulum-v1", **common).learn(300)
    for (name, a), b in zip(ours.policy.state_dict().items(), theirs.policy.state_dict().values(), strict=True):
        assert th.equal(a, b), name


def test_the_presets_arguments_written_once_reach_sb3s_sac():
    from stable_baselines3 import SAC

    from sb3_hopper.sac.preset import sb3_sac_arguments

    arguments = sb3_sac_arguments()
    theirs = SAC("MlpPolicy", "Pendulum-v1", **{**arguments, "buffer_size": 100})
    ours = ReportSAC("MlpPolicy", "Pendulum-v1", buffer_size=100)
    for name in ("learning_rate", "learning_starts", "batch_size", "tau", "gamma", "gradient_steps", "target_entropy"):
        assert getattr(theirs, name) == getattr(ours, name), name
    assert theirs.train_freq == ours.train_freq and theirs.policy.net_args["net_arch"] == ours.policy.net_args["net_arch"]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"gamma": 1.5}, r"gamma=1.5 is out of range: accepted values are in \(0.0, 1.0\]"),
    ({"tau": 5}, r"tau=5 is out of range"),
    ({"learning_rate": -1e-3}, r"learning_rate=-0.001 is invalid"),
    ({"batch_size": 0}, r"batch_size=0 is invalid: expected an integer >= 1"),
    ({"buffer_size": 2.5}, r"buffer_size=2.5 is invalid"),
    ({"gradient_steps": -2}, r"gradient_steps=-2 is invalid"),  # 0 is SB3's "collect without training": accepted
    # The SBX engine's other initialisation: SB3's engine draws PyTorch's only (sac_tuned.yml names it for both)
    ({"weight_init": "flax"}, r"weight_init='flax' is invalid for SB3's engine: it accepts only 'torch'"),
])  # fmt: skip
def test_bad_arguments_are_refused_before_any_env(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ReportSAC("MlpPolicy", "NoSuchEnv-v0", **kwargs)  # refused before the env id is even looked up


def test_weight_init_torch_is_sb3s_own_initialisation(tmp_path):
    # Accepted, recorded and saved; the networks are drawn as without it (the same seed, the same parameters)
    named = ReportSAC("MlpPolicy", "Pendulum-v1", buffer_size=100, seed=0, weight_init="torch")
    plain = ReportSAC("MlpPolicy", "Pendulum-v1", buffer_size=100, seed=0)
    named.save(tmp_path / "model")
    assert named.weight_init == "torch" and ReportSAC.load(tmp_path / "model").weight_init == "torch"
    # SAC's positional arguments still come in SAC's order (learning_rate third), as SB3's class takes them
    assert ReportSAC("MlpPolicy", "Pendulum-v1", 1e-3, 100).learning_rate == 1e-3
    for (name, value), other in zip(named.policy.state_dict().items(), plain.policy.state_dict().values(), strict=True):
        assert th.equal(value, other), name


def test_a_discrete_action_space_is_a_sentence():
    with pytest.raises(ValueError, match=r"action space Discrete\(2\) is not supported by ReportSAC: accepted is a Box"):
        ReportSAC("MlpPolicy", "CartPole-v1", buffer_size=100)


def test_a_non_finite_update_stops_training_and_keeps_the_finite_parameters(tmp_path):
    from sb3_hopper import NonFiniteLossError

    model = ReportSAC("MlpPolicy", "Pendulum-v1", buffer_size=1000, start_steps=10, learning_starts=10, train_freq=5,
                      gradient_steps=1, batch_size=8, seed=0)  # fmt: skip
    model.learn(20)
    finite = {name: value.clone() for name, value in model.policy.state_dict().items()}
    model.learning_rate = float("inf")  # the next update's steps are infinite
    model.lr_schedule = lambda _: float("inf")
    with pytest.raises(NonFiniteLossError, match="became non-finite"):
        model.learn(20, reset_num_timesteps=False)
    assert model._finite()
    for name, value in model.policy.state_dict().items():
        assert th.equal(value, finite[name]), name  # the parameters of before the failing update
    model.save(tmp_path / "model")
    assert all(th.isfinite(p).all() for p in ReportSAC.load(tmp_path / "model").policy.parameters())
