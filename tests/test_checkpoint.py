"""Checkpoints: a run stopped mid-way resumes from its last checkpoint, and ends whole with its curve continued."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from envs import InterruptAt
from stable_baselines3.common.callbacks import BaseCallback

from sb3_hopper.callbacks import checkpoint
from sb3_hopper.common.config import ConfigError
from sb3_hopper.experiments.judge import resumable
from sb3_hopper.run import RunSpec, run

PENDULUM = str(Path(__file__).parent / "pendulum.yml")


def _spec(algo="gae_reinforce", timesteps=1200, **kwargs):
    fields = dict(env_id="Pendulum-v1", timesteps=timesteps, config=PENDULUM, eval_freq=200, eval_episodes=1,
                  eval_at_start=True, final_episodes=1, eval_envs=1, checkpoint_freq=400)  # fmt: skip
    overrides = {"n_steps": 50} if algo == "gae_reinforce" else {"learning_starts": 100, "buffer_size": 5000, "batch_size": 64}
    overrides.update(kwargs.pop("overrides", {}))
    fields.update(kwargs)
    return RunSpec(algo, overrides=overrides, **fields)


class _Seen(BaseCallback):
    """What the resumed learn() starts from."""

    def __init__(self):
        super().__init__()
        self.start = None

    def _on_training_start(self):
        buffer = getattr(self.model, "replay_buffer", None)
        self.start = (self.num_timesteps, None if buffer is None else buffer.size())

    def _on_step(self):
        return True


@pytest.mark.parametrize("algo", ["gae_reinforce", "sac_auto"])
def test_a_stopped_run_resumes_from_its_checkpoint_and_its_curve_continues(tmp_path, algo):
    folder = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):  # after the checkpoints at 400 and 800, before the end
        run(_spec(algo), folder, callbacks=[InterruptAt(1000)])
    saved = checkpoint.read(checkpoint.find(folder))
    assert saved["timesteps"] == 800 and (folder / "interrupted.json").is_file()
    dead_curve = np.load(folder / "evaluations.npz")["timesteps"]
    assert dead_curve.max() == 1000  # evaluated after the checkpoint: dropped, and made again by the resumed run

    seen = _Seen()
    result = run(_spec(algo), folder, callbacks=[seen], resume=resumable)
    assert seen.start[0] == 800
    if algo == "sac_auto":
        assert seen.start[1] == 800  # the replay buffer of the checkpoint, every transition before it
    timesteps = np.load(folder / "evaluations.npz")["timesteps"]
    assert timesteps.tolist() == list(range(0, 1201, 200))  # none lost, none made twice
    assert result["evaluations"] == 7 and result["timesteps"] == 1200
    (resumed,) = result["resumed"]
    assert resumed["timesteps"] == 800 and resumed["interrupted"]["signal"] == "SIGINT"
    assert resumed["interrupted"]["timesteps"] == 1000
    assert not (folder / "interrupted.json").exists()
    assert checkpoint.find(folder) is None and not list(folder.glob("checkpoint*"))  # a whole run keeps none
    assert json.loads((folder / "result.json").read_text())["resumed"] == result["resumed"]
    if algo == "sac_auto":  # alpha's log continues too: each thousand once
        logged = np.genfromtxt(folder / "train_log.csv", delimiter=",", names=True)["timesteps"]
        assert logged.tolist() == [150, 1000, 1200]  # the first update (after learning_starts), every 1000, the end


@pytest.mark.parametrize(("algo", "fixed"), [("sac_auto", None), ("sac_fixed", 0.3)])
def test_sac_runs_log_alpha_and_the_losses_and_plot_them(tmp_path, algo, fixed):
    from sb3_hopper.experiments.report import FolderRuns, write_train_log_plots

    folder = tmp_path / "runs" / algo / "seed0"
    overrides = {} if fixed is None else {"ent_coef": fixed}  # Pendulum's entry has none: SAC's auto
    result = run(_spec(algo, timesteps=1100, checkpoint_freq=0, overrides=overrides), folder)
    log = np.genfromtxt(folder / "train_log.csv", delimiter=",", names=True)
    assert log["timesteps"].tolist() == [150, 1000, 1100]
    assert {"ent_coef", "actor_loss", "critic_loss"} <= set(log.dtype.names)
    assert ("ent_coef_loss" in log.dtype.names) == (fixed is None)  # only an auto-tuned alpha has a loss
    if fixed is None:
        assert log["ent_coef"][0] == pytest.approx(1.0, rel=0.1) and log["ent_coef"][-1] < log["ent_coef"][0]
    else:
        np.testing.assert_allclose(log["ent_coef"], fixed)
    (path,) = write_train_log_plots(tmp_path, FolderRuns(record={}, runs=[result]))
    assert path.name == f"train_log_{algo}.png" and path.stat().st_size > 10_000


def test_the_curve_before_the_checkpoint_is_the_uninterrupted_runs(tmp_path):
    whole = run(_spec(checkpoint_freq=0), tmp_path / "whole")
    assert whole["resumed"] == []
    with pytest.raises(KeyboardInterrupt):
        run(_spec(), tmp_path / "stopped", callbacks=[InterruptAt(1000)])
    run(_spec(), tmp_path / "stopped", resume=resumable)
    curves = [np.load(tmp_path / name / "evaluations.npz") for name in ("whole", "stopped")]
    # The same seed: the same evaluations up to the checkpoint (800), the resumed run's own after it
    np.testing.assert_array_equal(curves[0]["timesteps"], curves[1]["timesteps"])
    np.testing.assert_array_equal(curves[0]["results"][:5], curves[1]["results"][:5])


def test_a_checkpoint_is_written_whole(tmp_path, monkeypatch):
    folder = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(_spec(), folder, callbacks=[InterruptAt(500)])
    first = checkpoint.read(checkpoint.find(folder))
    assert first["timesteps"] == 400

    def dies(folder):
        raise KeyboardInterrupt  # killed once the next checkpoint's files are written, before its renames

    monkeypatch.setattr(checkpoint, "_fsynced", dies)
    with pytest.raises(KeyboardInterrupt):
        run(_spec(), folder, resume=resumable)
    monkeypatch.undo()
    # The checkpoint of before is whole and still the one found; the one being written is not taken
    assert checkpoint.read(checkpoint.find(folder))["timesteps"] == 400
    assert checkpoint.read(folder / "checkpoint.tmp")["timesteps"] == 800
    result = run(_spec(), folder, resume=resumable)
    # Resumed from 400 twice (the second call's work after it is lost with it): each resumption and its stop recorded
    assert [entry["timesteps"] for entry in result["resumed"]] == [400, 400]
    assert [entry["interrupted"]["timesteps"] for entry in result["resumed"]] == [500, 800]
    assert np.load(folder / "evaluations.npz")["timesteps"].tolist() == list(range(0, 1201, 200))


def test_a_checkpoint_between_its_two_renames_is_found(tmp_path):
    folder = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(_spec(), folder, callbacks=[InterruptAt(500)])
    os.replace(folder / "checkpoint", folder / "checkpoint.old")  # killed after the first rename
    assert checkpoint.find(folder) == folder / "checkpoint.old"
    assert run(_spec(), folder, resume=resumable)["resumed"][0]["timesteps"] == 400


def test_a_checkpoint_of_another_run_is_refused(tmp_path):
    folder = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(_spec(), folder, callbacks=[InterruptAt(500)])
    with pytest.raises(ConfigError, match="holds a checkpoint of another run"):
        run(_spec(seed=1), folder, resume=resumable)
    assert checkpoint.find(folder) is not None  # nothing removed


def test_a_run_given_no_judge_refuses_a_folder_that_holds_a_checkpoint_and_resumes_with_one(tmp_path):
    folder = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run(_spec(), folder, callbacks=[InterruptAt(1000)])

    def files():
        return {path.relative_to(folder): path.read_bytes() for path in folder.rglob("*") if path.is_file()}

    before = files()
    said = r"holds a checkpoint \(.*checkpoint\) and run\(\) was given no judge of it: pass resume=sb3_hopper\.experiments"
    with pytest.raises(ConfigError, match=said):
        run(_spec(), folder)
    assert files() == before  # nothing overwritten, nothing removed
    result = run(_spec(), folder, resume=resumable)  # the judge: resumed from its checkpoint, as before
    assert [entry["timesteps"] for entry in result["resumed"]] == [800] and result["timesteps"] == 1200


def test_checkpoint_freq_is_checked():
    with pytest.raises(ConfigError, match=r"checkpoint_freq=-1 is invalid"):
        run(_spec(checkpoint_freq=-1), Path("unused"))


ARGS = ["--rows", "gae_reinforce", "--seeds", "0", "--timesteps", "20000", "--eval-freq", "2000", "--eval-episodes",
        "1", "--final-episodes", "1", "--eval-envs", "1", "--workers", "1", "--checkpoint-freq", "4000"]  # fmt: skip


@pytest.mark.slow
def test_a_killed_reproduce_resumes_the_run_at_its_checkpoint(tmp_path):
    out = tmp_path / "results"
    command = [sys.executable, "-m", "sb3_hopper.cli", "reproduce", "--out", str(out), *ARGS]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    work = out / "runs" / "gae_reinforce" / ".seed0.tmp"
    deadline = time.monotonic() + 240
    while checkpoint.find(work) is None or checkpoint.read(checkpoint.find(work))["timesteps"] < 8000:
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)  # the whole group: no handler runs, nothing is saved on the way out
    process.wait()
    rerun = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    result = json.loads((out / "runs" / "gae_reinforce" / "seed0" / "result.json").read_text())
    assert result["resumed"][0]["timesteps"] >= 8000 and result["resumed"][0]["interrupted"] is None
    timesteps = np.load(out / "runs" / "gae_reinforce" / "seed0" / "evaluations.npz")["timesteps"]
    assert timesteps.tolist() == list(range(0, 20001, 2000))


@pytest.mark.parametrize("algo", ["gae_reinforce", "sac_auto"])
def test_a_run_stopped_in_its_final_evaluation_keeps_its_training(tmp_path, algo, monkeypatch):
    import sb3_hopper.run as run_module

    folder = tmp_path / "run"
    evaluate = run_module.evaluate_policy

    def stopped(*args, **kwargs):  # SIGTERM in the final evaluation, after the whole budget is trained
        raise run_module.Interrupted(signal.SIGTERM)

    monkeypatch.setattr(run_module, "evaluate_policy", stopped)
    with pytest.raises(run_module.Interrupted):
        run(_spec(algo), folder)
    saved = checkpoint.read(checkpoint.find(folder))
    assert saved["timesteps"] == 1200 and saved["finished"]  # the trained model, not the one of 800 steps
    if algo == "sac_auto":
        assert not (checkpoint.find(folder) / "replay_buffer.pkl").exists()  # it trains no more: no buffer written
    with pytest.raises(run_module.Interrupted):  # stopped in that evaluation again: both resumptions are kept
        run(_spec(algo), folder, resume=resumable)
    monkeypatch.setattr(run_module, "evaluate_policy", evaluate)
    seen = _Seen()
    result = run(_spec(algo), folder, callbacks=[seen], resume=resumable)
    assert seen.start is None  # no learn() again: straight to the final evaluation
    assert len(result["resumed"]) == 2
    for resumed in result["resumed"]:
        assert resumed["timesteps"] == 1200 and resumed["interrupted"]["signal"] == "SIGTERM"
    assert result["timesteps"] == 1200 and result["evaluations"] == 7
    assert np.load(folder / "evaluations.npz")["timesteps"].tolist() == list(range(0, 1201, 200))
    assert checkpoint.find(folder) is None


@pytest.mark.parametrize(
    ("buffer_size", "optimize"), [(5000, False), (5000, True), (250, False)], ids=["filling", "optimized", "full"]
)
def test_a_checkpoints_replay_buffer_is_the_models_after_loading(tmp_path, buffer_size, optimize):
    from stable_baselines3 import SAC

    kwargs = dict(optimize_memory_usage=True, replay_buffer_kwargs={"handle_timeout_termination": False}) if optimize else {}
    model = SAC("MlpPolicy", "Pendulum-v1", buffer_size=buffer_size, learning_starts=300, seed=0, **kwargs)
    model.learn(400)  # 400 transitions: a buffer of 5000 not full, one of 250 full and wrapped
    buffer = model.replay_buffer
    checkpoint.save_buffer(model, tmp_path / "trimmed.pkl")
    model.save_replay_buffer(tmp_path / "whole.pkl")
    trimmed, whole = ((tmp_path / name).stat().st_size for name in ("trimmed.pkl", "whole.pkl"))
    if buffer.full:
        assert trimmed == whole
    else:  # its 401 slots of 5000 (the transitions and the one after), not the preallocated whole
        assert trimmed < whole * 0.15

    loaded = SAC("MlpPolicy", "Pendulum-v1", buffer_size=buffer_size, seed=1, **kwargs)
    loaded.load_replay_buffer(tmp_path / "trimmed.pkl")
    checkpoint.restore_buffer(loaded.replay_buffer)
    again = loaded.replay_buffer
    assert (again.pos, again.full, again.buffer_size) == (buffer.pos, buffer.full, buffer.buffer_size)
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        mine, theirs = getattr(buffer, name, None), getattr(again, name, None)
        if mine is None:  # optimize_memory_usage keeps no next_observations
            assert theirs is None
        else:
            assert theirs.dtype == mine.dtype
            np.testing.assert_array_equal(theirs, mine)
    # It samples as the model's: the same indices give the same transitions, the next observations included
    np.random.seed(3)
    first = buffer.sample(64)
    np.random.seed(3)
    second = again.sample(64)
    for a, b in zip(first, second, strict=True):
        if a is None:  # a field of the samples this buffer has not (n-step discounts)
            assert b is None
        else:
            np.testing.assert_array_equal(a.cpu().numpy(), b.cpu().numpy())
