"""Checkpoints not taken at their word: a manifest that claims more than was trained, a truncated or deleted file, files
of different moments, a checkpoint of another run under a forged spec. Each resumes what its files show was trained,
or is set aside (kept, renamed ``checkpoint.broken-N``) and the run starts again from the last whole state."""

import json
import re
import shutil
import signal

import numpy as np
import pytest
from envs import InterruptAt
from stable_baselines3.common.callbacks import BaseCallback
from test_checkpoint import _Seen, _spec  # the same tiny Pendulum runs

from sb3_hopper.callbacks import checkpoint
from sb3_hopper.experiments.judge import resumable
from sb3_hopper.run import run

CURVE = list(range(0, 1201, 200))  # the evaluations of a whole run of 1200 steps


class _StopAt(BaseCallback):
    """Ends training at a step, as an early-stopping callback does (returns False)."""

    def __init__(self, at_step):
        super().__init__()
        self.at_step = at_step

    def _on_step(self):
        return self.num_timesteps < self.at_step


def _stopped(folder, algo="gae_reinforce", at=1000, **kwargs):
    """A run stopped by Ctrl-C at ``at``: its checkpoint is the one of the multiple of 400 before."""
    with pytest.raises(KeyboardInterrupt):
        run(_spec(algo, **kwargs), folder, callbacks=[InterruptAt(at)], resume=resumable)
    return folder / "checkpoint"


def _edit(saved, **changes):
    path = saved / "checkpoint.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), **changes}))


def _truncate(path):
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _curve(folder):
    return np.load(folder / "evaluations.npz")["timesteps"].tolist()


@pytest.mark.parametrize("algo", ["gae_reinforce", "sac_auto"])
def test_a_checkpoint_claimed_finished_short_of_its_budget_trains_the_rest(tmp_path, algo):
    folder = tmp_path / "run"
    saved = _stopped(folder, algo)
    _edit(saved, finished=True, timesteps=1200)  # its word: the whole budget trained; its model has 800 steps
    seen = _Seen()
    with pytest.warns(UserWarning, match=r"checkpoint\.json.*1200.*model\.zip.*800"):
        result = run(_spec(algo), folder, callbacks=[seen], resume=resumable)
    assert seen.start[0] == 800  # trained on from what was trained, not scored as whole
    if algo == "sac_auto":
        assert seen.start[1] == 800
    assert result["timesteps"] == 1200 and result["evaluations"] == 7 and _curve(folder) == CURVE
    assert [entry["timesteps"] for entry in result["resumed"]] == [800]  # the model's count, not the manifest's


def test_a_run_stopped_by_its_callback_short_of_its_budget_resumes_with_its_buffer(tmp_path, monkeypatch):
    import sb3_hopper.run as run_module

    folder = tmp_path / "run"
    evaluate = run_module.evaluate_policy

    def stopped(*args, **kwargs):  # SIGTERM in the final evaluation
        raise run_module.Interrupted(signal.SIGTERM)

    monkeypatch.setattr(run_module, "evaluate_policy", stopped)
    with pytest.raises(run_module.Interrupted):
        run(_spec("sac_auto"), folder, callbacks=[_StopAt(600)])
    saved = checkpoint.find(folder)
    assert checkpoint.read(saved)["finished"] and checkpoint.read(saved)["timesteps"] == 600
    assert (saved / "replay_buffer.pkl").is_file()  # short of its budget: it may train on, so its buffer is kept
    monkeypatch.setattr(run_module, "evaluate_policy", evaluate)
    seen = _Seen()
    with pytest.warns(UserWarning, match=r"finished.*600.*1200"):
        result = run(_spec("sac_auto"), folder, callbacks=[seen], resume=resumable)
    # The step whose callback ended learn() is counted, its transition not stored (SB3's order): 599 of 600
    assert seen.start == (600, 599) and result["timesteps"] == 1200


def _damage(saved, name, how):
    if how == "truncated":
        _truncate(saved / name)
    else:
        (saved / name).unlink()


@pytest.mark.parametrize(
    ("algo", "name", "how"),
    [
        ("gae_reinforce", "model.zip", "truncated"),
        ("gae_reinforce", "model.zip", "deleted"),
        ("gae_reinforce", "evaluation.npz", "truncated"),
        ("gae_reinforce", "evaluation.npz", "deleted"),
        ("gae_reinforce", "best_model.zip", "truncated"),
        ("gae_reinforce", "best_model.zip", "deleted"),
        ("gae_reinforce", "checkpoint.json", "truncated"),
        ("gae_reinforce", "checkpoint.json", "deleted"),
        ("sac_auto", "replay_buffer.pkl", "truncated"),
        ("sac_auto", "replay_buffer.pkl", "deleted"),  # not resumed with an empty buffer: not the same run
    ],
)
def test_a_broken_checkpoint_is_set_aside_and_the_run_starts_again(tmp_path, algo, name, how):
    folder = tmp_path / "run"
    saved = _stopped(folder, algo)
    _damage(saved, name, how)
    damaged = (saved / name).read_bytes() if how == "truncated" else None
    said = rf"{re.escape(str(folder / 'checkpoint'))}: .*{name}.*set aside as .*checkpoint\.broken-1"
    with pytest.warns(UserWarning, match=said):
        result = run(_spec(algo), folder, resume=resumable)
    assert result["timesteps"] == 1200 and result["resumed"] == []  # from scratch: no failed try counted
    assert result["evaluations"] == 7 and _curve(folder) == CURVE
    aside = folder / "checkpoint.broken-1"
    assert checkpoint.read(aside) is None or checkpoint.read(aside)["timesteps"] == 800  # kept as it was
    if damaged is not None:
        assert (aside / name).read_bytes() == damaged
    # The run folder's files of the stopped run are kept beside it, not mixed into the new run's
    assert (aside / "run" / "evaluations.npz").is_file() and (aside / "run" / "interrupted.json").is_file()
    assert not (folder / "interrupted.json").exists() and checkpoint.find(folder) is None
    again = run(_spec(algo), tmp_path / "again")  # never stopped: the same run, evaluation for evaluation
    curves = [np.load(path / "evaluations.npz")["results"] for path in (folder, tmp_path / "again")]
    np.testing.assert_array_equal(*curves)
    assert again["performance"] == result["performance"]


def test_a_broken_checkpoint_falls_back_to_the_older_whole_one(tmp_path):
    folder = tmp_path / "run"
    older = _stopped(folder, at=500)  # the checkpoint of 400
    shutil.copytree(older, tmp_path / "older")
    _stopped(folder)  # resumed from 400, stopped at 1000: the checkpoint of 800
    shutil.copytree(tmp_path / "older", folder / "checkpoint.old")  # as between the renames of a later one
    _truncate(folder / "checkpoint" / "model.zip")
    with pytest.warns(UserWarning, match=r"model\.zip"):
        result = run(_spec(), folder, resume=resumable)
    # Resumed once, from 400 (the try from the broken one is no resumption), its stop at 1000 recorded
    assert [(entry["timesteps"], entry["interrupted"]["timesteps"]) for entry in result["resumed"]] == [(400, 1000)]
    assert result["timesteps"] == 1200 and _curve(folder) == CURVE
    assert (folder / "checkpoint.broken-1" / "model.zip").is_file()


def test_a_checkpoint_of_another_seed_under_a_forged_spec_is_not_resumed(tmp_path):
    zero, one = tmp_path / "seed0", tmp_path / "seed1"
    _stopped(zero)
    shutil.copytree(zero, one)  # seed 0's run copied into seed 1's folder, its manifest's spec edited to match
    manifest = json.loads((one / "checkpoint" / "checkpoint.json").read_text())
    _edit(one / "checkpoint", spec={**manifest["spec"], "seed": 1})
    with pytest.warns(UserWarning, match=r"model\.zip.*seed 0.*not 1"):
        result = run(_spec(seed=1), one, resume=resumable)
    assert result["seed"] == 1 and result["resumed"] == []
    assert (one / "checkpoint.broken-1").is_dir()


def _of_before(tmp_path, algo="gae_reinforce"):
    """A run stopped at 1000 (checkpoint of 800), and a copy of its checkpoint of 400."""
    folder = tmp_path / "run"
    _stopped(folder, algo, at=500)
    shutil.copytree(folder / "checkpoint", tmp_path / "of400")
    _stopped(folder, algo)
    return folder / "checkpoint", tmp_path / "of400"


@pytest.mark.parametrize(
    ("algo", "name", "why"),
    [
        ("gae_reinforce", "evaluation.npz", "evaluations end at 400"),  # the curve cut back: 600 and 800 would be lost
        ("sac_auto", "replay_buffer.pkl", "400 transitions"),  # a buffer missing the transitions after 400
    ],
)
def test_a_checkpoint_whose_files_are_of_another_moment_is_set_aside(tmp_path, algo, name, why):
    saved, of400 = _of_before(tmp_path, algo)
    shutil.copy2(of400 / name, saved / name)
    with pytest.warns(UserWarning, match=why):
        result = run(_spec(algo), saved.parent, resume=resumable)
    assert result["resumed"] == [] and result["evaluations"] == 7 and _curve(saved.parent) == CURVE


def test_a_checkpoint_trained_past_its_budget_is_not_scored_in_it(tmp_path):
    longer = run(_spec(timesteps=2000, checkpoint_freq=0), tmp_path / "longer")
    assert longer["timesteps"] == 2000
    saved = _stopped(tmp_path / "run")
    # A run of 2000 steps, whole, put into a 1200 run's checkpoint
    copies = {"model.zip": "model.zip", "best_model.zip": "best_model.zip", "evaluations.npz": "evaluation.npz"}
    for name, there in copies.items():
        shutil.copy2(tmp_path / "longer" / name, saved / there)
    _edit(saved, timesteps=2000, finished=True)
    with pytest.warns(UserWarning, match=r"2000.*past.*1200"):
        result = run(_spec(), tmp_path / "run", resume=resumable)
    assert result["timesteps"] == 1200 and result["resumed"] == []


def test_the_evaluation_state_is_the_curves_not_the_manifests(tmp_path):
    folder = tmp_path / "run"
    saved = _stopped(folder)
    _edit(saved, evaluation={"eval_seconds": 0.5, "best_mean_reward": 1e9, "last_mean_reward": 1e9})
    result = run(_spec(), folder, resume=resumable)
    means = np.load(folder / "evaluations.npz")["results"].mean(axis=1)
    assert result["best_eval_mean"] == pytest.approx(means.max())  # not the 1e9 the manifest claims
    assert result["weights"] == "best"


@pytest.mark.parametrize(
    "changes",
    [{"train_seconds": "abc"}, {"train_seconds": -1e9}, {"train_seconds": 1e300}, {"resumed": "x"}, {"evaluation": []},
     {"timesteps": "800"}],
    ids=["seconds-text", "seconds-negative", "seconds-1e300", "resumed-text", "evaluation-list", "timesteps-text"],
)  # fmt: skip
def test_a_manifest_of_typed_garbage_is_a_broken_checkpoint(tmp_path, changes):
    folder = tmp_path / "run"
    _edit(_stopped(folder), **changes)
    with pytest.warns(UserWarning, match=r"checkpoint\.json"):
        result = run(_spec(), folder, resume=resumable)
    assert result["resumed"] == [] and result["timesteps"] == 1200 and result["fps"] > 0
    assert (folder / "checkpoint.broken-1").is_dir()


def _curve_edit(saved, change):
    path = saved / "evaluation.npz"
    with np.load(path) as loaded:
        arrays = dict(loaded)
    change(arrays)
    np.savez(path, **arrays)


def _nan_step(arrays):
    arrays["timesteps"] = arrays["timesteps"].astype(float)
    arrays["timesteps"][1] = np.nan


def _nan_returns(arrays):
    arrays["results"][1, :] = np.nan


def _nested_data(saved):
    """model.zip with its data entry (JSON) nested 100,000 deep, its other entries as they were."""
    import zipfile

    path = saved / "model.zip"
    with zipfile.ZipFile(path) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist()}
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, "[" * 100_000 + "]" * 100_000 if name == "data" else data)


NESTED = "[" * 100_000 + "]" * 100_000  # JSON nested deeper than Python's stack: json.loads raises RecursionError
# Each made every rerun fail with a traceback (a NaN step: int(); steps as strings: np.diff; nesting: RecursionError) or
# resumed a run whose NaN returns could never be counted, or deleted the stopped run without a word (a file)
CRASHED = {
    "nan-timestep": (lambda saved: _curve_edit(saved, _nan_step), r"evaluation\.npz: its timesteps .* are not counts"),
    "timesteps-as-text": (lambda saved: _curve_edit(saved, lambda a: a.update(timesteps=a["timesteps"].astype(str))),
                          r"evaluation\.npz: it is not a curve"),
    "nan-returns": (lambda saved: _curve_edit(saved, _nan_returns), r"evaluation\.npz: it holds non-finite returns"),
    "nested-checkpoint-json": (lambda saved: (saved / "checkpoint.json").write_text(NESTED), r"checkpoint\.json is"),
    "nested-model-data": (_nested_data, r"model\.zip is unreadable \(its data entry is nested too deep"),
    "checkpoint-a-file": (lambda saved: (shutil.rmtree(saved), saved.write_text("my notes\n")),
                          r"checkpoint is a file, not a checkpoint's folder"),
}  # fmt: skip


@pytest.mark.parametrize("case", CRASHED)
def test_a_checkpoint_that_failed_every_rerun_is_set_aside_and_the_run_starts_again(tmp_path, case):
    folder = tmp_path / "run"
    saved = _stopped(folder)
    spoil, why = CRASHED[case]
    spoil(saved)
    with pytest.warns(UserWarning, match=rf"checkpoint: {why}.*set aside as .*checkpoint\.broken-1"):
        result = run(_spec(), folder, resume=resumable)
    assert result["timesteps"] == 1200 and result["resumed"] == [] and _curve(folder) == CURVE
    aside = folder / "checkpoint.broken-1"
    if case == "checkpoint-a-file":  # kept, with the stopped run's files beside it
        assert (aside / "checkpoint").read_text() == "my notes\n" and (aside / "run" / "evaluations.npz").is_file()
    else:
        assert (aside / "model.zip").is_file()
    assert checkpoint.find(folder) is None


@pytest.mark.parametrize("how", ["folder", "nested"])
def test_an_interruption_record_that_is_a_folder_or_nested_too_deep_is_said_and_the_run_resumes(tmp_path, how):
    folder = tmp_path / "run"
    _stopped(folder)
    record = folder / "interrupted.json"
    record.unlink()
    if how == "folder":  # someone's folder: kept, under another name
        record.mkdir()
        (record / "mine.txt").write_text("mine\n")
    else:
        record.write_text(NESTED)
    with pytest.warns(UserWarning, match=r"interrupted\.json is unreadable \((IsADirectoryError|ValueError: nested)"):
        result = run(_spec(), folder, resume=resumable)
    (resumed,) = result["resumed"]
    assert resumed["timesteps"] == 800 and "unreadable" in resumed["interrupted"] and result["timesteps"] == 1200
    assert not record.exists()
    if how == "folder":
        assert (folder / "interrupted.json.broken-1" / "mine.txt").read_text() == "mine\n"


def test_an_unreadable_interruption_record_is_said_and_the_run_resumes(tmp_path):
    folder = tmp_path / "run"
    _stopped(folder)
    (folder / "interrupted.json").write_text('{"signal": "SIGI')  # cut short
    with pytest.warns(UserWarning, match=r"interrupted\.json is unreadable"):
        result = run(_spec(), folder, resume=resumable)
    (resumed,) = result["resumed"]
    assert resumed["timesteps"] == 800 and "unreadable" in resumed["interrupted"] and result["timesteps"] == 1200


def _reproduce_protocol():
    from sb3_hopper.experiments.protocol import Protocol

    return Protocol(env_id="Pendulum-v1", timesteps=1200, eval_freq=200, eval_episodes=1, final_episodes=1, seeds=(0,),
                    rows=("gae_reinforce",), extra={"n_steps": 50}, eval_envs=1, checkpoint_freq=400)  # fmt: skip


@pytest.mark.parametrize("fault", ["forged-finished", "truncated-model"])
def test_reproduce_finishes_a_run_whose_checkpoint_lies_or_is_broken(tmp_path, fault):
    from sb3_hopper.experiments.folder import work_dir
    from sb3_hopper.experiments.judge import steps_left
    from sb3_hopper.experiments.protocol import run_spec
    from sb3_hopper.experiments.reproduce import train_run

    protocol, out = _reproduce_protocol(), tmp_path / "results"
    work = work_dir(out, "gae_reinforce", 0, protocol)
    with pytest.raises(KeyboardInterrupt):
        run(run_spec("gae_reinforce", 0, protocol), work, callbacks=[InterruptAt(1000)])
    if fault == "forged-finished":
        _edit(work / "checkpoint", finished=True, timesteps=1200)
        with pytest.warns(UserWarning, match="finished"):
            assert steps_left(out, "gae_reinforce", 0, protocol) == 400  # what its model has left, not 0
    else:
        _truncate(work / "checkpoint" / "model.zip")
    with pytest.warns(UserWarning, match=r"model\.zip"):
        result = train_run("gae_reinforce", 0, protocol, out)  # the first rerun finishes it
    assert result["timesteps"] == 1200 and result["evaluations"] == 7
    assert _curve(out / "runs" / "gae_reinforce" / "seed0") == CURVE
