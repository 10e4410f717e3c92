"""PolicyDiagnosticsCallback: what it measures against a direct computation, and that measuring changes nothing."""

import copy
import csv
import math
from dataclasses import replace

import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback

from sb3_hopper import GAEReinforce, OneStepActorCritic
from sb3_hopper.callbacks import PolicyDiagnosticsCallback
from sb3_hopper.callbacks.diagnostics import COLUMNS
from sb3_hopper.common.config import ConfigError
from sb3_hopper.experiments.judge import record_differences
from sb3_hopper.experiments.protocol import Protocol, run_spec
from sb3_hopper.experiments.report import load_diagnostics, write_diagnostics_plots
from sb3_hopper.run import RunSpec, run, spec_record


def parameters(model) -> list[np.ndarray]:
    return [p.detach().numpy().copy() for p in model.policy.parameters()]


@pytest.mark.parametrize("cls, kwargs", [(GAEReinforce, {"n_steps": 128}), (OneStepActorCritic, {})])
def test_measuring_changes_nothing_that_is_trained(cls, kwargs, tmp_path):
    plain = cls("MlpPolicy", "Pendulum-v1", seed=3, max_grad_norm=0.5, **kwargs).learn(1500)
    measured = cls("MlpPolicy", "Pendulum-v1", seed=3, max_grad_norm=0.5, **kwargs)
    callback = PolicyDiagnosticsCallback(diagnostics_freq=300, n_states=100, log_path=str(tmp_path))
    measured.learn(1500, callback=callback)
    for a, b in zip(parameters(plain), parameters(measured), strict=True):
        np.testing.assert_array_equal(a, b)
    with open(tmp_path / "diagnostics.csv") as file:
        rows = list(csv.DictReader(file))
    assert tuple(rows[0]) == COLUMNS and len(rows) == len(callback.rows) >= 4
    steps = [float(row["timesteps"]) for row in rows]
    # One measurement at the first rollout end on or after each multiple of 300 steps
    assert steps == sorted(steps) and [step // 300 for step in steps] == sorted({step // 300 for step in steps})
    if cls is GAEReinforce:  # rollouts of 128 steps; the last update of learn() is measured at its end
        assert steps == [128, 384, 640, 1024, 1280, 1536]
    assert all(float(row["kl"]) >= 0 and float(row["std_min"]) <= float(row["std_mean"]) <= float(row["std_max"])
               for row in rows)  # fmt: skip


class Shift(BaseCallback):
    """In place of an update: the action mean's bias moved by ``bias``, the log-std by ``log_std`` (starting at 0)."""

    def __init__(self, bias: float, log_std: float):
        super().__init__()
        self.bias, self.log_std = bias, log_std

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        with th.no_grad():
            self.model.policy.action_net.bias += self.bias
            self.model.policy.log_std_net.bias += self.log_std  # its weight is 0 at the start: the same std everywhere


def test_kl_is_the_closed_form_of_the_update_and_std_the_policys():
    model = GAEReinforce("MlpPolicy", "Pendulum-v1", n_steps=64, seed=0, learning_rate=1e-12, critic_learning_rate=1e-12)
    diagnostics = PolicyDiagnosticsCallback(diagnostics_freq=64, n_states=64)
    bias, log_std = 0.3, -0.2
    # The shift runs after the diagnostics' rollout end: between the two measurements, as an update would
    model.learn(64 * 3, callback=[diagnostics, Shift(bias, log_std)])

    def kl(m1: float, s1: float, m2: float, s2: float) -> float:  # KL(N(m1, s1) || N(m2, s2))
        return math.log(s2 / s1) + (s1**2 + (m1 - m2) ** 2) / (2 * s2**2) - 0.5

    # The action mean moves by the bias shift in every state; Pendulum has one action dimension
    first, second = diagnostics.rows[:2]
    assert first["kl"] == pytest.approx(kl(0, 1, bias, math.exp(log_std)), rel=1e-4)
    assert second["kl"] == pytest.approx(kl(0, math.exp(log_std), bias, math.exp(2 * log_std)), rel=1e-4)
    assert first["std_mean"] == pytest.approx(1.0) and second["std_mean"] == pytest.approx(math.exp(log_std), rel=1e-5)
    assert first["entropy"] == pytest.approx(0.5 * math.log(2 * math.pi * math.e))


class Snapshot(BaseCallback):
    """The policy at each rollout's end, before the update that follows."""

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        self.policy = copy.deepcopy(self.model.policy)


def gradient_norm(loss: th.Tensor, policy, model, optimizer) -> float:
    """The norm of ``loss``'s gradient over the parameters of ``policy`` that ``optimizer`` of ``model`` updates."""
    names = {id(p): name for name, p in model.policy.named_parameters()}
    own = dict(policy.named_parameters())
    params = [own[names[id(p)]] for group in optimizer.param_groups for p in group["params"]]
    grads = th.autograd.grad(loss, params, allow_unused=True)
    return th.linalg.vector_norm(th.stack([th.linalg.vector_norm(g) for g in grads if g is not None])).item()


def test_gradient_norms_are_those_before_clipping():
    model = GAEReinforce("MlpPolicy", "Pendulum-v1", n_steps=64, n_critic_updates=1, seed=0, max_grad_norm=1e-3)
    snapshot = Snapshot()
    model.learn(64, callback=snapshot)  # one rollout, one update
    data = model.rollout_buffer.get()
    policy = snapshot.policy  # before the update
    # The actor's loss (no advantage normalisation, no entropy bonus by default)
    loss = -(data.advantages * policy.get_distribution(data.observations).log_prob(data.actions)).mean()
    norm = gradient_norm(loss, policy, model, model.policy.optimizer)
    logged = model.logger.name_to_value
    assert logged["train/grad_norm"] == pytest.approx(norm, rel=1e-4) and norm > 1e-3  # it was clipped
    # The critic's one step: its parameters are not the actor's, so the actor's step left them as they were
    value_loss = ((policy.predict_values(data.observations).flatten() - data.returns) ** 2).mean()
    critic_norm = gradient_norm(value_loss, policy, model, model.critic_optimizer)
    assert logged["train/critic_grad_norm"] == pytest.approx(critic_norm, rel=1e-4) and critic_norm > 1e-3


def test_no_gradient_norm_without_clipping():
    model = GAEReinforce("MlpPolicy", "Pendulum-v1", n_steps=64, seed=0).learn(64)
    assert "train/grad_norm" not in model.logger.name_to_value


def test_run_writes_diagnostics_and_refuses_them_off_policy(tmp_path):
    pytest.importorskip("matplotlib")  # the experiments extra draws the figure
    spec = RunSpec("gae_reinforce", env_id="Pendulum-v1", timesteps=600, config="tests/pendulum.yml", eval_freq=200,
                   eval_episodes=1, final_episodes=1, diagnostics_freq=200)  # fmt: skip
    run(spec, tmp_path / "runs" / "gae_reinforce" / "seed0")
    assert load_diagnostics(tmp_path / "runs" / "gae_reinforce" / "seed0")["kl"].size >= 2
    assert write_diagnostics_plots(tmp_path) == [tmp_path / "diagnostics_gae_reinforce.png"]
    with pytest.raises(ConfigError, match="diagnostics_freq=200 is invalid for 'sac_auto'"):
        run(RunSpec("sac_auto", env_id="Pendulum-v1", timesteps=600, config="tests/pendulum.yml", diagnostics_freq=200),
            tmp_path / "sac")  # fmt: skip
    assert not (tmp_path / "sac").exists()


@pytest.mark.parametrize("kwargs", [{"diagnostics_freq": 0}, {"n_states": -1}, {"diagnostics_freq": 1.5}])
def test_bad_arguments_are_refused(kwargs):
    with pytest.raises(ValueError, match=f"{next(iter(kwargs))}="):
        PolicyDiagnosticsCallback(**kwargs)


def test_an_off_policy_model_is_refused():
    with pytest.raises(TypeError, match="on-policy algorithms"):
        SAC("MlpPolicy", "Pendulum-v1", learning_starts=10).learn(20, callback=PolicyDiagnosticsCallback(10))


def test_reproduce_measures_the_on_policy_rows_and_reuses_runs_made_without():
    protocol = Protocol(diagnostics_freq=1000)
    assert run_spec("gae_reinforce", 0, protocol).diagnostics_freq == 1000
    assert run_spec("sac_auto", 0, protocol).diagnostics_freq == 0
    assert run_spec("sac_auto", 0, replace(protocol, sac_backend="sbx")).diagnostics_freq == 0
    made_without = spec_record(run_spec("gae_reinforce", 0, Protocol()))
    assert record_differences(made_without, spec_record(run_spec("gae_reinforce", 0, protocol))) == []


def test_a_squashed_mean_stays_inside_the_action_bounds(tmp_path):
    model = GAEReinforce("MlpPolicy", "Pendulum-v1", n_steps=64, seed=0, policy_kwargs={"squash_mean": True})
    with th.no_grad():
        model.policy.action_net.bias.fill_(50.0)  # far above Pendulum's bound of 2 unsquashed
    obs = th.as_tensor(np.random.default_rng(0).normal(size=(16, 3)), dtype=th.float32)
    mean = model.policy.get_distribution(obs).distribution.mean
    assert th.all(mean <= 2.0) and th.allclose(mean, th.full_like(mean, 2.0))  # center 0 + half range 2 x tanh(~50)
    diagnostics = PolicyDiagnosticsCallback(64, n_states=64)
    model.learn(128, callback=diagnostics)
    assert all(row["out_of_bounds"] == 0.0 for row in diagnostics.rows)
    model.save(tmp_path / "model.zip")
    loaded = GAEReinforce.load(tmp_path / "model.zip")
    assert loaded.policy.squash_mean
    np.testing.assert_allclose(
        loaded.predict(obs.numpy(), deterministic=True)[0], model.predict(obs.numpy(), deterministic=True)[0]
    )


def test_squash_mean_needs_finite_bounds():
    with pytest.raises(ValueError, match="squash_mean=True is invalid for the action space Discrete"):
        GAEReinforce("MlpPolicy", "CartPole-v1", policy_kwargs={"squash_mean": True})
