"""The report's SAC on the SBX engine: the same preset and switch, save/load with the engine recorded, parity."""

import json
import sys
from dataclasses import replace

import numpy as np
import pytest
from helpers import counting_random_actions, hide_module
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_hopper import FIXED_ALPHA, ReportSAC
from sb3_hopper.callbacks import AUCEvalCallback
from sb3_hopper.cli import main
from sb3_hopper.sac import JAX_INSTALL, sac_class, saved_backend

pytest.importorskip("sbx")

from sb3_hopper.sac.sbx_sac import ReportSBXSAC

SMALL = dict(batch_size=64, policy_kwargs=dict(net_arch=[32, 32]), seed=0)


def test_the_switch():
    assert sac_class() is ReportSAC and sac_class("sb3") is ReportSAC and sac_class("sbx") is ReportSBXSAC
    with pytest.raises(ValueError, match=r"backend='tf' is invalid: accepted values are \('sb3', 'sbx'\)"):
        sac_class("tf")


def test_same_preset_on_both_engines():
    ours, theirs = ReportSAC("MlpPolicy", "Pendulum-v1"), ReportSBXSAC("MlpPolicy", "Pendulum-v1")
    for name in ("buffer_size", "batch_size", "tau", "gamma", "start_steps", "learning_starts", "gradient_steps"):
        assert getattr(ours, name) == getattr(theirs, name), name
    assert ours.train_freq == theirs.train_freq and theirs.policy.net_arch_pi == theirs.policy.net_arch_qf == [256, 256]
    assert theirs.lr_schedule(1.0) == 3e-4 and theirs.ent_coef_init == "auto"
    assert (ours.backend, theirs.backend) == ("sb3", "sbx")
    with pytest.raises(ValueError, match="start_steps=-1 is invalid"):
        ReportSBXSAC("MlpPolicy", "Pendulum-v1", start_steps=-1)


def test_random_actions_and_first_update_are_separate():
    model = ReportSBXSAC("MlpPolicy", "Pendulum-v1", start_steps=300, learning_starts=100, **SMALL)
    random_actions = counting_random_actions(model)
    model.learn(100)
    assert model._n_updates == 0 and len(random_actions) == 100
    model.learn(400, reset_num_timesteps=False)
    assert len(random_actions) == 300  # random actions until start_steps, updates from learning_starts
    assert model._n_updates == 50 * 8  # after steps 150, 200, ..., 500


def test_save_load_predict_and_the_wrong_class(tmp_path):
    model = ReportSBXSAC("MlpPolicy", "Pendulum-v1", ent_coef=FIXED_ALPHA, start_steps=100, learning_starts=100, **SMALL)
    model.learn(300)
    model.save(tmp_path / "sbx")
    obs = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)
    loaded = ReportSBXSAC.load(tmp_path / "sbx")
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    assert (loaded.backend, loaded.start_steps, saved_backend(tmp_path / "sbx.zip")) == ("sbx", 100, "sbx")
    with pytest.raises(ValueError, match=r"trained by the 'sbx' engine, not 'sb3': load it with .*ReportSBXSAC\.load"):
        ReportSAC.load(tmp_path / "sbx.zip")

    ReportSAC("MlpPolicy", "Pendulum-v1", **SMALL).save(tmp_path / "sb3")
    assert saved_backend(tmp_path / "sb3") == "sb3"
    with pytest.raises(ValueError, match=r"trained by the 'sb3' engine, not 'sbx': load it with sb3_hopper\.ReportSAC\.load"):
        ReportSBXSAC.load(tmp_path / "sb3.zip")


def test_auc_callback_and_evaluation(tmp_path):
    model = ReportSBXSAC("MlpPolicy", "Pendulum-v1", start_steps=100, learning_starts=100, **SMALL)
    callback = AUCEvalCallback(
        model.env, eval_freq=200, n_eval_episodes=1, best_model_save_path=str(tmp_path), log_path=str(tmp_path), verbose=0
    )
    model.learn(400, callback=callback)
    assert list(callback.timesteps) == [200, 400] and callback.auc[0] != 0
    best = ReportSBXSAC.load(tmp_path / "best_model.zip")
    returns, _ = evaluate_policy(best, model.env, n_eval_episodes=1, return_episode_rewards=True)
    assert len(returns) == 1


def test_without_sbx_the_switch_says_how_to_install_it(monkeypatch):
    monkeypatch.delitem(sys.modules, "sb3_hopper.sac.sbx_sac")  # imported again, without sbx
    hide_module(monkeypatch, "sbx")
    with pytest.raises(ImportError, match="sb3-hopper\\[jax\\]") as error:
        sac_class("sbx")
    assert JAX_INSTALL in str(error.value)


def test_cli_train_and_evaluate_on_sbx(tmp_path, capsys):
    args = ["train", "sac_auto", "--sac-backend", "sbx", "--timesteps", "300", "--eval-freq", "150", "--eval-episodes", "1"]
    args += ["--final-eval-episodes", "1", "--log-dir", str(tmp_path), "--verbose", "0"]
    args += ["-p", "start_steps=100", "learning_starts=100", "batch_size=32", "gradient_steps=5", "buffer_size=1000"]
    args += ["weight_init=torch"]  # an argument of the SBX engine only: checked against its class, kept in config.yml
    assert main(args) == 0
    run_dir = tmp_path / "sac_auto_Hopper-v4_seed0"
    assert json.loads((run_dir / "result.json").read_text())["timesteps"] == 300
    model = ReportSBXSAC.load(run_dir / "model.zip")
    assert model.backend == "sbx" and model.weight_init == "torch"
    assert main(["evaluate", str(run_dir), "--episodes", "1"]) == 0


# Same budget and threshold for both engines: an untrained policy scores about -1200 on Pendulum
PARITY = dict(start_steps=1000, learning_starts=500, batch_size=128, train_freq=20, gradient_steps=20, seed=0)


@pytest.mark.parametrize("cls", [ReportSAC, ReportSBXSAC], ids=["sb3", "sbx"])
def test_both_engines_learn_pendulum_in_the_same_budget(cls):
    model = cls("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[64, 64]), **PARITY)
    untrained, _ = evaluate_policy(model, model.env, n_eval_episodes=5)
    model.learn(8000)
    trained, _ = evaluate_policy(model, model.env, n_eval_episodes=10)
    print(f"{cls.__name__}: untrained {untrained:.0f}, trained {trained:.0f}")
    assert untrained < -700 and trained > -400


def test_reproduce_keeps_both_engines_apart_in_one_folder(tmp_path):
    from sb3_hopper.experiments.reproduce import Protocol, reproduce

    small = {"buffer_size": 2000, "start_steps": 100, "learning_starts": 100, "batch_size": 32, "gradient_steps": 5}
    protocol = Protocol(
        timesteps=300, eval_freq=150, eval_episodes=1, final_episodes=1, seeds=(0,), rows=("sac_auto",), extra=small
    )
    for backend in ("sb3", "sbx"):
        reproduce(replace(protocol, sac_backend=backend), tmp_path, workers=1, echo=lambda _: None)
    assert sorted(path.name for path in (tmp_path / "runs").iterdir()) == ["sac_auto", "sac_auto_sbx"]
    assert ReportSBXSAC.load(tmp_path / "runs" / "sac_auto_sbx" / "seed0" / "best_model.zip").backend == "sbx"
    table = (tmp_path / "table.md").read_text()
    made_with = ", overridden: " + ", ".join(f"{key}={value}" for key, value in small.items())
    assert f"| SAC, auto-tuned alpha{made_with} | 1 |" in table
    assert f"| SAC, auto-tuned alpha (SBX engine){made_with} | 1 |" in table


def _layers_sb3(model):
    """SB3's SAC: (weight, bias) of the actor's Linear layers and of the first critic's, in order."""
    from torch import nn

    actor = [module for module in model.actor.modules() if isinstance(module, nn.Linear)]
    critic = [module for module in model.critic.qf0.modules() if isinstance(module, nn.Linear)]
    return [(layer.weight.detach().numpy().T, layer.bias.detach().numpy()) for layer in actor + critic]


def _layers_sbx(model):
    """SBX's SAC: (kernel, bias) of the actor's Dense layers and of the first vmapped critic's, in order."""
    actor = model.policy.actor_state.params["params"]
    (critics,) = model.policy.qf_state.params["params"].values()
    layers = [(np.asarray(actor[name]["kernel"]), np.asarray(actor[name]["bias"])) for name in sorted(actor)]
    layers += [(np.asarray(critics[name]["kernel"][0]), np.asarray(critics[name]["bias"][0])) for name in sorted(critics)]
    return layers


def test_torch_initialisation_matches_sb3s_weight_statistics():
    sb3 = _layers_sb3(ReportSAC("MlpPolicy", "Hopper-v4", buffer_size=100, seed=0))
    torch_like = ReportSBXSAC("MlpPolicy", "Hopper-v4", buffer_size=100, seed=0, weight_init="torch")
    flax = _layers_sbx(ReportSBXSAC("MlpPolicy", "Hopper-v4", buffer_size=100, seed=0))
    # SBX orders the actor's heads mean then log std, as SB3's mu and log_std
    for (w_ours, b_ours), (w_sb3, b_sb3) in zip(_layers_sbx(torch_like), sb3, strict=True):
        assert w_ours.shape == w_sb3.shape and b_ours.shape == b_sb3.shape
        bound = 1 / np.sqrt(w_ours.shape[0])  # uniform in [-1/sqrt(fan_in), 1/sqrt(fan_in)], weights and biases
        assert np.abs(w_ours).max() <= bound and np.abs(b_ours).max() <= bound
        np.testing.assert_allclose(w_ours.std(), w_sb3.std(), rtol=0.15)
        np.testing.assert_allclose(b_ours.std(), b_sb3.std(), rtol=0.5 if len(b_ours) < 10 else 0.15)
    # Flax's default is another start: zero biases and larger weights (lecun_normal: std 1/sqrt(fan_in))
    (w_flax, b_flax), (w_sb3, _) = flax[0], sb3[0]
    assert not b_flax.any() and w_flax.std() > 1.5 * w_sb3.std()
    assert _same(torch_like.policy.qf_state.params, torch_like.policy.qf_state.target_params)


def _same(tree, other):
    """Whether two JAX parameter trees hold the same arrays."""
    import jax

    leaves, other_leaves = jax.tree_util.tree_leaves(tree), jax.tree_util.tree_leaves(other)
    return len(leaves) == len(other_leaves) and all(
        np.array_equal(np.asarray(a), np.asarray(b)) for a, b in zip(leaves, other_leaves, strict=True)
    )


def test_torch_initialisation_is_seeded_kept_through_save_load_and_checked(tmp_path):
    early = dict(start_steps=50, learning_starts=50, train_freq=10, gradient_steps=2, buffer_size=1000)
    first = ReportSBXSAC("MlpPolicy", "Pendulum-v1", weight_init="torch", **SMALL, **early)
    again = ReportSBXSAC("MlpPolicy", "Pendulum-v1", weight_init="torch", **SMALL, **early)
    assert _same(first.policy.actor_state.params, again.policy.actor_state.params)
    first.learn(200)  # trained weights: loading must keep them, not draw the initialisation again
    assert not _same(first.policy.actor_state.params, again.policy.actor_state.params)
    first.save(tmp_path / "model")
    loaded = ReportSBXSAC.load(tmp_path / "model")
    assert loaded.weight_init == "torch"
    for state in ("actor_state", "qf_state"):
        assert _same(getattr(first.policy, state).params, getattr(loaded.policy, state).params), state
    assert _same(first.policy.qf_state.target_params, loaded.policy.qf_state.target_params)
    with pytest.raises(ValueError, match=r"weight_init='xavier' is invalid: accepted values are \('flax', 'torch'\)"):
        ReportSBXSAC("MlpPolicy", "Pendulum-v1", weight_init="xavier")


def test_reproduce_gives_the_sbx_engine_its_own_arguments():
    from sb3_hopper.experiments.protocol import Protocol, run_spec

    protocol = Protocol(extra={"qf_learning_rate": 1e-3, "n_critic_updates": 5})
    assert run_spec("sac_auto", 0, replace(protocol, sac_backend="sbx")).overrides == {"qf_learning_rate": 1e-3}
    assert run_spec("sac_auto", 0, protocol).overrides == {}  # SB3's SAC has no such argument
    assert run_spec("gae_reinforce", 0, protocol).overrides == {"n_critic_updates": 5}
    from sb3_hopper.run import build

    _, env, model = build(run_spec("sac_auto", 0, replace(protocol, sac_backend="sbx", extra={"weight_init": "torch"})))
    env.close()
    assert isinstance(model, ReportSBXSAC) and model.weight_init == "torch"


def test_a_non_finite_update_on_sbx_stops_and_keeps_the_finite_parameters(monkeypatch):
    import jax
    from sbx import SAC as SBXSAC

    from sb3_hopper import NonFiniteLossError

    model = ReportSBXSAC("MlpPolicy", "Pendulum-v1", buffer_size=1000, start_steps=10, learning_starts=10, train_freq=5,
                         gradient_steps=1, **SMALL)  # fmt: skip
    model.learn(20)
    before = model.policy.actor_state.params
    real_train = SBXSAC.train

    def corrupting(self, gradient_steps, batch_size):
        real_train(self, gradient_steps, batch_size)
        nan = jax.tree_util.tree_map(lambda leaf: leaf * float("nan"), self.policy.actor_state.params)
        self.policy.actor_state = self.policy.actor_state.replace(params=nan)

    monkeypatch.setattr(SBXSAC, "train", corrupting)
    with pytest.raises(NonFiniteLossError, match="became non-finite"):
        model.learn(20, reset_num_timesteps=False)
    assert model._finite() and _same(model.policy.actor_state.params, before)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_the_finite_check_finds_one_bad_number_in_any_network(value):
    import jax

    model = ReportSBXSAC("MlpPolicy", "Pendulum-v1", buffer_size=1000, **SMALL)
    assert model._finite()
    states = {"actor_state": "params", "qf_state": "target_params"}
    for state_name, field in states.items():
        state = getattr(model.policy, state_name)
        leaves, treedef = jax.tree_util.tree_flatten(getattr(state, field))
        for index in (0, len(leaves) - 1):  # the first and the last leaf of each tree, one number each
            broken = list(leaves)
            broken[index] = broken[index].at[(0,) * broken[index].ndim].set(value)
            setattr(model.policy, state_name, state.replace(**{field: jax.tree_util.tree_unflatten(treedef, broken)}))
            assert not model._finite(), (state_name, field, index)
        setattr(model.policy, state_name, state)
    coefficient = model.ent_coef_state
    model.ent_coef_state = coefficient.replace(params=jax.tree_util.tree_map(lambda leaf: leaf * value, coefficient.params))
    assert not model._finite()
    model.ent_coef_state = coefficient
    assert model._finite()
