"""reproduce on Ray: the local backend's files from a local instance; failed tasks retried; a resume runs what is missing."""

import json
import os
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
from helpers import hide_module

pytest.importorskip("matplotlib")
pytest.importorskip("scipy")
pytest.importorskip("ray")

import ray

from sb3_hopper.cli import main
from sb3_hopper.experiments.ray_backend import RAY_INSTALL, reproduce_ray
from sb3_hopper.experiments.reproduce import Protocol, reproduce, run_dir, train_run

TINY = Protocol(
    timesteps=300, eval_freq=150, eval_episodes=1, final_episodes=2, seeds=(0, 1), rows=("reinforce", "one_step_ac")
)
QUIET = dict(echo=lambda _: None)


@pytest.fixture(scope="module")
def local_ray():
    # One Ray instance for the module, limited to this machine's cores
    ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def _files(out: Path) -> set[str]:
    return {str(path.relative_to(out)) for path in out.rglob("*") if path.is_file()}


def _result(out: Path, row: str, seed: int) -> dict:
    result = json.loads((run_dir(out, row, seed) / "result.json").read_text())
    for timing in ("train_seconds", "eval_seconds", "fps"):  # the machine's, not the run's
        result.pop(timing)
    return result


def test_same_files_and_results_as_the_local_backend(local_ray, tmp_path):
    reproduce(TINY, tmp_path / "local", workers=2, **QUIET)
    results = reproduce_ray(TINY, tmp_path / "ray", **QUIET)
    assert len(results) == 4 and not any("error" in result for result in results)
    assert _files(tmp_path / "ray") == _files(tmp_path / "local")
    for row in TINY.rows:
        for seed in TINY.seeds:  # same seeds, one torch thread each: the same runs
            assert _result(tmp_path / "ray", row, seed) == _result(tmp_path / "local", row, seed)
    assert (tmp_path / "ray" / "table.md").read_text() == (tmp_path / "local" / "table.md").read_text()


def test_a_task_that_fails_once_is_retried(local_ray, tmp_path):
    marker = tmp_path / "failed_once"

    def flaky(row, seed, protocol, out):
        if not marker.exists():
            marker.touch()
            raise RuntimeError("a transient failure")
        return train_run(row, seed, protocol, out)

    protocol = replace(TINY, rows=("reinforce",), seeds=(0,))
    (result,) = reproduce_ray(protocol, tmp_path / "out", max_retries=1, run_fn=flaky, **QUIET)
    assert marker.exists() and "error" not in result and result["timesteps"] >= 300


def test_a_task_that_keeps_failing_is_reported_and_the_others_go_on(local_ray, tmp_path):
    def broken(row, seed, protocol, out):
        if seed == 1:
            raise RuntimeError("always fails")
        return train_run(row, seed, protocol, out)

    protocol = replace(TINY, rows=("reinforce",))
    results = reproduce_ray(protocol, tmp_path / "out", max_retries=1, run_fn=broken, **QUIET)
    errors = {result["seed"]: result.get("error") for result in results}
    assert errors[0] is None and "always fails" in errors[1]
    assert (tmp_path / "out" / "table.md").is_file()  # written from the runs that finished


def test_a_worker_killed_mid_run_leaves_no_result_and_the_retry_finishes_it(local_ray, tmp_path):
    marker = tmp_path / "killed_once"

    def killed(row, seed, protocol, out):
        if not marker.exists():
            marker.touch()
            work = run_dir(out, row, seed).parent / f".seed{seed}.tmp"
            work.mkdir(parents=True)
            (work / "evaluations.npz").write_text("half written")
            os._exit(1)  # the worker process dies, as on a lost node
        return train_run(row, seed, protocol, out)

    protocol = replace(TINY, rows=("reinforce",), seeds=(0,))
    (result,) = reproduce_ray(protocol, tmp_path / "out", max_retries=1, run_fn=killed, **QUIET)
    assert "error" not in result
    assert _files(tmp_path / "out" / "runs") == _files_of_a_run(tmp_path)


def _files_of_a_run(tmp_path: Path) -> set[str]:
    reference = tmp_path / "reference"
    reproduce(replace(TINY, rows=("reinforce",), seeds=(0,)), reference, workers=1, **QUIET)
    return _files(reference / "runs")


def test_resume_runs_only_what_is_missing(local_ray, tmp_path):
    out = tmp_path / "out"
    reproduce_ray(TINY, out, **QUIET)
    # A run killed mid-way: its final folder gone, a half-written temporary one left
    shutil.rmtree(run_dir(out, "one_step_ac", 1))
    (run_dir(out, "one_step_ac", 1).parent / ".seed1.tmp").mkdir()
    ran = []

    def record(row, seed, protocol, out_dir):
        ran.append((row, seed))  # in the worker: the closure's list is a copy, the result tells the driver
        result = train_run(row, seed, protocol, out_dir)
        return {**result, "ran_here": True}

    results = reproduce_ray(TINY, out, run_fn=record, **QUIET)
    assert sorted((r["row"], r["seed"]) for r in results if r.get("ran_here")) == [("one_step_ac", 1)]
    assert (run_dir(out, "one_step_ac", 1) / "result.json").is_file()
    assert not (run_dir(out, "one_step_ac", 1).parent / ".seed1.tmp").exists()


def test_cli_on_ray(tmp_path, capsys):
    argv = ["reproduce", "--backend", "ray", "--workers", "2", "--out", str(tmp_path), "--rows", "reinforce"]
    argv += ["--seeds", "0", "--timesteps", "300", "--eval-freq", "150", "--eval-episodes", "1", "--final-episodes", "2"]
    assert main(argv) == 0
    assert "REINFORCE without GAE" in capsys.readouterr().out
    assert (run_dir(tmp_path, "reinforce", 0) / "result.json").is_file()


def test_without_ray_a_clear_message(monkeypatch, tmp_path, capsys):
    hide_module(monkeypatch, "ray")
    assert main(["reproduce", "--backend", "ray", "--out", str(tmp_path), "--rows", "reinforce", "--seeds", "0"]) == 2
    assert RAY_INSTALL in capsys.readouterr().err
