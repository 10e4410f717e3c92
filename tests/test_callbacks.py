"""AUCEvalCallback: AUC on known curves, timestep-based frequency, best model, SB3's own algorithms, EvalCallback's
signature."""

import inspect

import numpy as np
import pytest
from envs import TargetEnv
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback, StopTrainingOnRewardThreshold
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecNormalize

from sb3_hopper import OneStepActorCritic, Reinforce
from sb3_hopper.callbacks import REPORT_AUC_SCALE, AUCEvalCallback, curve_auc, report_auc


@pytest.mark.parametrize(("timesteps", "returns", "auc", "normalized"), [
    ([0, 1000, 2000], [5.0, 5.0, 5.0], 10_000.0, 5.0),  # constant
    ([0, 1000], [0.0, 100.0], 50_000.0, 50.0),  # linear: half the rectangle
    ([0, 100, 1000], [0.0, 10.0, 10.0], 500.0 + 9000.0, 9500.0 / 1000),  # uneven spacing
    ([1000, 3000], [2.0, 4.0], 6000.0, 3.0),  # divided by the span from the first evaluation, not by 3000
    ([500], [7.0], 0.0, 7.0),  # a single point: no area, its return as the average
])  # fmt: skip
def test_curve_auc(timesteps, returns, auc, normalized):
    assert curve_auc(timesteps, returns) == (pytest.approx(auc), pytest.approx(normalized))


def test_report_auc_unit():
    # The report's 41: an average return of 410 over 100k steps
    auc, normalized = curve_auc([0, 100_000], [410.0, 410.0])
    assert normalized == pytest.approx(410.0) and report_auc(auc) == pytest.approx(41.0)
    assert report_auc(auc) == auc / REPORT_AUC_SCALE


def test_curve_auc_rejects_bad_curves():
    with pytest.raises(ValueError, match="strictly increasing"):
        curve_auc([0, 0], [1, 2])
    with pytest.raises(ValueError, match="same length"):
        curve_auc([0, 1], [1])


@pytest.mark.parametrize("n_envs", [1, 4])
def test_eval_freq_counts_timesteps(n_envs, tmp_path):
    callback = AUCEvalCallback(TargetEnv(), eval_freq=100, n_eval_episodes=2, eval_at_start=True, log_path=str(tmp_path),
                               verbose=0, warn=False)  # fmt: skip
    model = Reinforce("MlpPolicy", make_vec_env(TargetEnv, n_envs=n_envs), n_steps=10, n_critic_updates=1, seed=0)
    model.learn(400, callback=callback)
    assert callback.timesteps == [0, 100, 200, 300, 400]
    saved = np.load(tmp_path / "evaluations.npz")
    np.testing.assert_array_equal(saved["timesteps"], callback.timesteps)
    assert saved["results"].shape == (5, 2) and saved["ep_lengths"].shape == (5, 2)
    auc, normalized = curve_auc(callback.timesteps, saved["results"].mean(axis=1))
    assert float(saved["auc"]) == pytest.approx(auc) and float(saved["auc_normalized"]) == pytest.approx(normalized)
    rows = (tmp_path / "evaluations.csv").read_text().splitlines()
    assert rows[0].startswith("timesteps,mean_reward") and len(rows) == 6
    assert float(rows[-1].split(",")[5]) == pytest.approx(normalized)


def test_curve_kept_without_log_path_and_logged(tmp_path):
    callback = AUCEvalCallback(TargetEnv(), eval_freq=50, n_eval_episodes=1, verbose=0, warn=False)
    model = OneStepActorCritic("MlpPolicy", TargetEnv(), seed=0)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(200, callback=callback)
    assert callback.timesteps == [50, 100, 150, 200] and len(callback.results) == 4
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"eval/mean_reward", "eval/std_reward", "eval/auc", "eval/auc_normalized"} <= set(header)
    # Finishing twice (rl_zoo3 calls on_training_end again) changes nothing
    callback.on_training_end()
    callback.on_training_end()
    assert len(callback.timesteps) == 4


def test_best_model_and_vecnormalize_saved_on_improvement(tmp_path):
    env = VecNormalize(make_vec_env(TargetEnv, n_envs=2, seed=0))
    callback = AUCEvalCallback(TargetEnv(), eval_freq=100, n_eval_episodes=2,
                               best_model_save_path=str(tmp_path), verbose=0, warn=False)  # fmt: skip
    model = Reinforce("MlpPolicy", env, n_steps=10, n_critic_updates=1, seed=0)
    model.learn(300, callback=CallbackList([callback, CheckpointCallback(100, str(tmp_path / "ckpt"))]))
    assert isinstance(callback.eval_env, VecNormalize) and not callback.eval_env.training
    assert (tmp_path / "best_model.zip").is_file() and (tmp_path / "best_model_vecnormalize.pkl").is_file()
    assert callback.best_mean_reward == max(np.mean(r) for r in callback.results)


def test_a_best_model_that_loads_to_other_weights_is_caught(tmp_path):
    callback = AUCEvalCallback("Pendulum-v1", eval_freq=100, n_eval_episodes=1, best_model_save_path=str(tmp_path),
                               seed=0, verbose=0)  # fmt: skip
    model = Reinforce("MlpPolicy", "Pendulum-v1", n_steps=50, n_critic_updates=1, seed=0)
    model.learn(300, callback=callback)
    observations, actions = callback.best_probe
    assert observations.shape == (8, 3) and actions.shape == (8, 1)
    callback.check_best(Reinforce.load(tmp_path / "best_model.zip"))  # what was saved: passes
    other = Reinforce("MlpPolicy", "Pendulum-v1", n_steps=50, n_critic_updates=1, seed=1)  # other weights
    with pytest.raises(RuntimeError, match=r"does not load to the policy it saved: Reinforce\.load gave other actions"):
        callback.check_best(other)


def test_env_id_with_parallel_eval_envs():
    callback = AUCEvalCallback("Pendulum-v1", eval_freq=200, n_eval_episodes=4, n_eval_envs=2, seed=0, verbose=0)
    assert callback.eval_env.num_envs == 2
    PPO("MlpPolicy", "Pendulum-v1", n_steps=200, batch_size=50, seed=0).learn(400, callback=callback)
    assert callback.timesteps == [200, 400] and all(len(r) == 4 for r in callback.results)


def test_inside_sb3_sac():
    callback = AUCEvalCallback(make_vec_env("Pendulum-v1", seed=1), eval_freq=100, n_eval_episodes=1, verbose=0)
    SAC("MlpPolicy", "Pendulum-v1", learning_starts=50, batch_size=32, policy_kwargs=dict(net_arch=[16]), seed=0).learn(
        300, callback=callback
    )
    assert callback.timesteps == [100, 200, 300]


def test_bad_arguments():
    with pytest.raises(ValueError, match="eval_freq=0"):
        AUCEvalCallback(TargetEnv(), eval_freq=0)
    with pytest.raises(ValueError, match="n_eval_episodes=0"):
        AUCEvalCallback(TargetEnv(), n_eval_episodes=0)


def test_batched_evaluation_counts_every_episode_length_alike():
    # 20 episodes on 10 envs at once, 41 times or more: each env runs its share to the end, so short episodes are not
    # over-counted (counting the first 20 episodes to end would give a mean length of about 9.1, not 10.5)
    from envs import RandomLengthEnv

    model = Reinforce("MlpPolicy", RandomLengthEnv(), seed=0)
    callback = AUCEvalCallback(
        make_vec_env(RandomLengthEnv, n_envs=10, seed=3), eval_freq=1, n_eval_episodes=20, eval_at_start=True, verbose=0
    )
    model.learn(40, callback=callback)
    assert len(callback.results) >= 41 and all(len(returns) == 20 for returns in callback.results)
    returns = np.concatenate(callback.results)
    # Uniform on 1..20: mean 10.5, std 5.77, so the mean of 820 or more is within 4 standard errors (0.8) of 10.5
    assert abs(returns.mean() - 10.5) < 0.8


def test_batched_and_sequential_evaluations_measure_the_same_returns():
    # A fixed policy on Hopper (random initial states): the returns of 60 episodes on 1 env and on 10 envs
    from scipy import stats

    model = Reinforce("MlpPolicy", "Hopper-v4", seed=0)
    callbacks = {
        n_envs: AUCEvalCallback("Hopper-v4", n_eval_envs=n_envs, seed=100, n_eval_episodes=60, eval_at_start=True, verbose=0)
        for n_envs in (1, 10)
    }
    model.learn(1, callback=CallbackList(list(callbacks.values())))
    returns = {n_envs: np.array(callback.results[0]) for n_envs, callback in callbacks.items()}  # both before any update
    assert len(returns[1]) == len(returns[10]) == 60
    assert not np.array_equal(np.sort(returns[1]), np.sort(returns[10]))  # other initial states...
    assert stats.ks_2samp(returns[1], returns[10]).pvalue > 0.05  # ...from the same distribution
    assert abs(returns[1].mean() - returns[10].mean()) < 3 * returns[1].std() / np.sqrt(60) * np.sqrt(2)


def test_an_eval_env_of_other_spaces_fails_at_the_start_of_training():
    model = Reinforce("MlpPolicy", "Pendulum-v1", seed=0)
    callback = AUCEvalCallback("Hopper-v4", eval_freq=10_000, verbose=0)
    with pytest.raises(ValueError, match=r"eval_env's observation space Box.* is not the model's Box"):
        model.learn(10, callback=callback)
    assert model.num_timesteps == 0


def test_each_evaluation_line_says_the_time_elapsed_and_the_eta(capsys, monkeypatch):
    import sb3_hopper.callbacks.auc_eval as auc_eval

    clock = iter(range(0, 10_000, 10))  # every perf_counter() call 10 s later: an ETA of known arithmetic
    monkeypatch.setattr(auc_eval.time, "perf_counter", lambda: float(next(clock)))
    callback = AUCEvalCallback(TargetEnv(), eval_freq=100, n_eval_episodes=1, eval_at_start=False, verbose=1, warn=False)
    model = Reinforce("MlpPolicy", make_vec_env(TargetEnv), n_steps=10, n_critic_updates=1, seed=0)
    model.learn(400, callback=callback)
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("Eval num_timesteps=")]
    assert len(lines) == 4
    # At 100 of 400 steps, 30 s after the start (the clock read at the start, around the evaluation, then for the
    # line): three times that to go
    assert lines[0].endswith(", 30s elapsed, ETA 1m30s")
    assert lines[-1].endswith("s elapsed")  # the budget spent: no ETA


def test_positional_parameters_are_eval_callbacks():
    ours = list(inspect.signature(AUCEvalCallback).parameters.values())
    theirs = list(inspect.signature(EvalCallback).parameters.values())
    assert [(p.name, p.kind) for p in ours[: len(theirs)]] == [(p.name, p.kind) for p in theirs]
    # The rest, this class's own, are keyword-only
    assert [p.name for p in ours[len(theirs) :]] == ["eval_at_start", "n_eval_envs", "seed"]
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in ours[len(theirs) :])


def test_own_parameters_given_positionally_are_refused():
    with pytest.raises(TypeError, match="positional argument"):
        AUCEvalCallback(TargetEnv(), None, None, 2, 100, None, None, True, False, 0, False, True)  # eval_at_start
    # EvalCallback's order: an eval_freq where callback_on_new_best belongs is named, not taken for a callback
    with pytest.raises(TypeError, match=r"callback_on_new_best=100 is invalid: expected a BaseCallback or None"):
        AUCEvalCallback(TargetEnv(), 100)


@pytest.mark.parametrize("callback_class", [EvalCallback, AUCEvalCallback])
def test_stop_on_reward_threshold_given_positionally(callback_class):
    # EvalCallback(eval_env, StopTrainingOnRewardThreshold(...)): TargetEnv's returns are above -1e6 from the start,
    # so the first evaluation (at 100 timesteps, one env: a call a timestep for EvalCallback too) stops training
    stop = StopTrainingOnRewardThreshold(reward_threshold=-1e6, verbose=0)
    callback = callback_class(TargetEnv(), stop, eval_freq=100, n_eval_episodes=1, verbose=0, warn=False)
    assert callback.callback_on_new_best is stop
    model = Reinforce("MlpPolicy", make_vec_env(TargetEnv), n_steps=10, n_critic_updates=1, seed=0)
    model.learn(1000, callback=callback)
    assert model.num_timesteps == 100 and callback.n_calls == 100
