"""sb3-hopper reproduce: every file on tiny budgets, resume without recomputing, table/plot rebuilt identically."""

import json
import types
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("matplotlib")
pytest.importorskip("scipy")

import sb3_hopper.experiments.judge as judge
import sb3_hopper.experiments.reproduce as reproduce_module
from sb3_hopper.callbacks.auc_eval import curve_auc
from sb3_hopper.cli import main
from sb3_hopper.experiments.report import iqm_ci, load_runs, row_label, write_table
from sb3_hopper.experiments.reproduce import Protocol, reproduce

TINY = Protocol(
    timesteps=400,
    eval_freq=200,
    eval_episodes=1,
    final_episodes=2,
    seeds=(0, 1),
    rows=("reinforce", "one_step_ac", "sac_auto"),
    extra={"buffer_size": 2000, "start_steps": 100, "learning_starts": 100, "batch_size": 32, "gradient_steps": 5},
)
# TINY without its SAC overrides, for protocols of on-policy rows only (an override that no row takes is refused)
ON_POLICY = {**TINY.__dict__, "extra": {}}


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("results")
    runs = reproduce(TINY, out, workers=2, echo=lambda _: None)
    assert len(runs) == 6 and not any("error" in run for run in runs)
    return out


def test_every_file(results):
    for name in ("protocol.json", "results.csv", "table.md", "learning_curves.png"):
        assert (results / name).is_file(), name
    for row in TINY.rows:
        for seed in TINY.seeds:
            run = results / "runs" / row / f"seed{seed}"
            assert {"result.json", "evaluations.npz", "evaluations.csv", "best_model.zip"} <= {p.name for p in run.iterdir()}
            result = json.loads((run / "result.json").read_text())
            assert result["evaluations"] == 3 and result["final_episodes"] == 2  # at 0, 200 and 400 steps
            assert result["threads"] == {"torch": 1}  # each run on one thread (the workers share the cores)
    table = (results / "table.md").read_text()
    assert "REINFORCE without GAE" in table and "SAC, auto-tuned alpha" in table and "1508 ± 38" in table
    assert len((results / "results.csv").read_text().splitlines()) == 7


def test_resume_skips_finished_runs(results):
    before = {path: path.stat().st_mtime_ns for path in results.glob("runs/*/seed*/result.json")}
    messages = []
    reproduce(TINY, results, workers=1, echo=messages.append)
    assert messages[0].startswith("6 runs already there, 0 to run")
    assert before == {path: path.stat().st_mtime_ns for path in results.glob("runs/*/seed*/result.json")}


def test_table_and_plot_rebuild_identically(results, capsys):
    table, csv, png = ((results / name).read_bytes() for name in ("table.md", "results.csv", "learning_curves.png"))
    for name in ("table.md", "results.csv", "learning_curves.png"):
        (results / name).unlink()
    assert main(["table", str(results)]) == 0 and main(["plot", str(results)]) == 0
    assert (results / "table.md").read_bytes() == table and (results / "results.csv").read_bytes() == csv
    assert (results / "learning_curves.png").read_bytes() == png


def test_a_row_made_with_overrides_is_labelled_with_them(tmp_path):
    # n_episodes is Reinforce's argument, not OneStepActorCritic's: only the REINFORCE row runs with it
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce", "one_step_ac"), "seeds": (0,), "extra": {"n_episodes": 2}})
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    lines = (tmp_path / "table.md").read_text().splitlines()
    assert any(line.startswith("| REINFORCE without GAE, overridden: n_episodes=2 | 1 |") for line in lines)
    assert any(line.startswith("| one-step actor-critic, offline | 1 |") for line in lines)


def test_the_table_names_the_libraries_and_the_runs_made_with_another_release(tmp_path):
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",)})
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    line = next(line for line in write_table(tmp_path).splitlines() if line.startswith("Libraries of the runs: "))
    versions = json.loads((tmp_path / "runs" / "reinforce" / "seed0" / "result.json").read_text())["versions"]
    assert f"mujoco {versions['mujoco']}" in line and f"torch {versions['torch']}" in line and "by run" not in line
    # Seed 1 made with another MuJoCo: still counted (the protocol is the same), and the table says which run had which
    path = tmp_path / "runs" / "reinforce" / "seed1" / "result.json"
    result = json.loads(path.read_text())
    result["versions"]["mujoco"] = "0.0.1"
    path.write_text(json.dumps(result))
    table = write_table(tmp_path)
    assert "| mujoco | runs (row seeds) |" in table
    assert f"| {versions['mujoco']} | reinforce 0 |" in table and "| 0.0.1 | reinforce 1 |" in table
    shared = table.split("Libraries of the runs: ")[1].split("; by run:")[0]
    assert "mujoco" not in shared and f"torch {versions['torch']}" in shared  # not among those all runs share
    # A library one run records and the other not (another engine's): not passed off as shared
    result["versions"]["jax"] = "0.0.2"
    path.write_text(json.dumps(result))
    table = write_table(tmp_path)
    assert f"| not recorded | {versions['mujoco']} | reinforce 0 |" in table and "| 0.0.2 | 0.0.1 | reinforce 1 |" in table
    assert "| REINFORCE without GAE | 2 |" in table


def test_a_run_made_with_an_entry_edited_since_is_not_reused(tmp_path):
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0,)})
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    assert reproduce_module.plan(protocol, tmp_path)[0] == []
    # The packaged entry is not ours to edit here: the run's record of it is, to the same effect
    config = tmp_path / "runs" / "reinforce" / "seed0" / "config.yml"
    record = yaml.safe_load(config.read_text())
    record["hyperparams"]["gamma"] = 0.5
    config.write_text(yaml.safe_dump(record, sort_keys=False))
    folder = json.loads((tmp_path / "protocol.json").read_text())  # the folder's record of its rows' entries, too
    folder["entries"]["reinforce"]["gamma"] = 0.5
    (tmp_path / "protocol.json").write_text(json.dumps(folder))
    with pytest.raises(reproduce_module.ReproduceError, match=r"entry key gamma: 0.5 -> 0.99"):
        reproduce_module.plan(protocol, tmp_path)
    # The dry run refuses it as the run does (it had counted the run as done: "0 runs to do")
    with pytest.raises(reproduce_module.ReproduceError, match=r"entry key gamma: 0.5 -> 0.99"):
        reproduce_module.dry_run(protocol, tmp_path, workers=1, echo=lambda _: None)
    # Its table does not give it today's label alone: the label is the entry's as it reads now
    label = "REINFORCE without GAE, made with an earlier version of the entry (gamma=0.5)"
    assert row_label("reinforce", load_runs(tmp_path), None, tmp_path) == label
    assert label in write_table(tmp_path)
    # A config.yml that cannot be read is not reused either, and says so
    config.write_text("hyperparams: [unclosed")
    with pytest.raises(reproduce_module.ReproduceError, match=r"config.yml is not valid YAML: while parsing"):
        reproduce_module.plan(protocol, tmp_path)


def test_a_run_without_its_entry_record_is_reused_with_a_warning_and_redone_with_redo(tmp_path):
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0,)})
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    folder = tmp_path / "runs" / "reinforce" / "seed0"
    (folder / "config.yml").unlink()  # as a run made before config.yml, which recorded no spec either (it came later)
    result = json.loads((folder / "result.json").read_text())
    (folder / "result.json").write_text(json.dumps({key: value for key, value in result.items() if key != "spec"}))
    messages: list[str] = []
    todo, reused = reproduce_module.plan(protocol, tmp_path, echo=messages.append)
    assert (todo, len(reused)) == ([], 1)
    assert any("holds 1 run of reinforce" in message and "unchecked; --redo" in message for message in messages)
    assert reproduce_module.plan(protocol, tmp_path, redo=True, echo=lambda _: None) == ([("reinforce", 0)], [])
    assert list((tmp_path / "superseded").glob("*/reinforce/seed0/result.json"))


def test_a_run_made_since_config_yml_without_it_is_not_counted_and_is_redone(tmp_path, capsys):
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0, 1)})
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    (tmp_path / "runs" / "reinforce" / "seed1" / "config.yml").unlink()  # its result.json records its spec
    table = write_table(tmp_path)
    assert "| REINFORCE without GAE | 1 |" in table
    assert "`runs/reinforce/seed1`: its config.yml is missing (the run was made after it was written)" in table
    messages: list[str] = []
    assert reproduce_module.plan(protocol, tmp_path, echo=messages.append)[0] == [("reinforce", 1)]
    assert any("seed1 is not a whole run (its config.yml is missing" in message for message in messages)
    assert list((tmp_path / "superseded").glob("*/reinforce/seed1/result.json"))  # kept aside, not deleted


def test_a_legacy_run_keeps_the_evaluation_schedule_of_its_curve_when_the_record_is_edited(tmp_path):
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0,)})
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    path = tmp_path / "runs" / "reinforce" / "seed0" / "result.json"
    result = json.loads(path.read_text())
    # Evaluations come at the first step on or after each multiple of 200 (past it where the envs' steps overshoot)
    curve = tmp_path / "runs" / "reinforce" / "seed0" / "evaluations.npz"
    with np.load(curve) as arrays:
        saved = {**arrays, "timesteps": np.array([0, 204, 400])}
    np.savez(curve, **saved)
    auc = dict(zip(("auc", "auc_normalized"), curve_auc(saved["timesteps"], saved["results"].mean(axis=1)), strict=True))
    result = {key: value for key, value in {**result, **auc}.items() if key != "spec"}  # a run of before it, its AUC
    path.write_text(json.dumps(result))  # its curve's
    assert "| REINFORCE without GAE | 1 |" in write_table(tmp_path)  # its curve: 1 episode every 200 steps, as recorded
    record = json.loads((tmp_path / "protocol.json").read_text())
    for key, value in (("eval_episodes", 20), ("eval_freq", 100)):
        (tmp_path / "protocol.json").write_text(json.dumps({**record, key: value}))
        table = write_table(tmp_path)
        assert "| REINFORCE without GAE |" not in table and f"made under another protocol: {key}" in table, table


def test_row_label_reads_legacy_runs_overrides_from_the_protocol_and_names_a_mix():
    plain, changed = {"spec": {"overrides": {}}}, {"spec": {"overrides": {"n_steps": 32}}}
    assert row_label("gae_reinforce_tuned", [plain, plain]) == "REINFORCE with GAE, tuned (8 envs x 32 steps)"
    assert row_label("gae_reinforce_tuned", [changed]).endswith("(8 envs x 32 steps), overridden: n_steps=32")
    assert row_label("gae_reinforce_tuned", [{}], {"extra": {"n_envs": 1}}).endswith(", overridden: n_envs=1")
    assert row_label("gae_reinforce_tuned", [plain, changed]).endswith(", runs with different overrides")
    # A legacy folder's overrides count for the rows that take them only (buffer_size is SAC's, not REINFORCE's)
    assert row_label("reinforce", [{}], {"extra": {"buffer_size": 2000}}) == "REINFORCE without GAE"


def test_half_written_run_is_never_read_and_is_redone(results, tmp_path):
    out = tmp_path / "partial"
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0,)})
    reproduce_module.start(protocol, out)  # the folder and its record, as a reproduction makes them before its runs
    (out / "runs" / "reinforce" / ".seed0.tmp").mkdir(parents=True)
    (out / "runs" / "reinforce" / ".seed0.tmp" / "evaluations.npz").write_text("half")
    assert reproduce_module.plan(protocol, out) == ([("reinforce", 0)], [])
    runs = reproduce(protocol, out, workers=1, echo=lambda _: None)
    assert runs[0]["row"] == "reinforce" and not (out / "runs" / "reinforce" / ".seed0.tmp").exists()


def test_a_failing_run_is_reported_and_the_others_go_on(tmp_path, monkeypatch):
    import sb3_hopper.run

    original = sb3_hopper.run.build

    def failing(spec, verbose=0):
        if spec.algo == "one_step_ac" and spec.seed == 1:
            raise RuntimeError("boom")
        return original(spec, verbose)

    monkeypatch.setattr(sb3_hopper.run, "build", failing)
    messages = []
    protocol = Protocol(**{**ON_POLICY, "rows": ("one_step_ac",)})
    runs = reproduce(protocol, tmp_path, workers=1, echo=messages.append)
    assert [("error" in run) for run in runs] == [False, True]
    assert any("one_step_ac seed 1 failed" in message and "boom" in message for message in messages)
    assert (tmp_path / "table.md").is_file()


def test_dry_run_prints_the_plan(tmp_path, capsys):
    assert main(["reproduce", "--dry-run", "--out", str(tmp_path), "--rows", "reinforce", "--seeds", "0", "1"]) == 0
    out = capsys.readouterr().out
    assert "reinforce: 2 runs" in out and "estimated" in out and "100000 steps per run" in out
    assert not (tmp_path / "runs").exists()


def test_the_estimate_counts_the_steps_a_rollout_takes(monkeypatch):
    # rl_zoo3's PPO on Hopper-v4 collects a rollout of 512 steps: learn(600) takes 1024 steps, each timed
    clock = iter([0.0, 2.0])  # the module's clock, read twice: before and after the timed learn
    monkeypatch.setattr(reproduce_module, "time", types.SimpleNamespace(perf_counter=lambda: next(clock)))
    protocol = Protocol(env_id="Hopper-v4", rows=("ppo_zoo",), seeds=(0,), timesteps=10_000)
    assert reproduce_module.calibrate(protocol) == {"ppo_zoo": 1024 / 2.0}


def test_the_estimate_of_a_sac_row_starts_its_clock_after_the_first_updates(monkeypatch):
    # The SBX engine compiles its update at the first one: timed, it halved the estimate of the report's SAC
    built, updates_at_start = [], []
    real_build = reproduce_module.build

    def build(spec):
        made = real_build(spec)
        built.append(made[2])
        return made

    def perf_counter():
        updates_at_start.append(built[-1]._n_updates)
        return float(len(updates_at_start))

    monkeypatch.setattr(reproduce_module, "build", build)
    monkeypatch.setattr(reproduce_module, "time", types.SimpleNamespace(perf_counter=perf_counter))
    reproduce_module.calibrate(Protocol(rows=("sac_auto",), seeds=(0,), timesteps=1000), steps=50)
    assert updates_at_start[0] > 0 and updates_at_start[1] > updates_at_start[0]


@pytest.mark.parametrize(
    "override, message",
    [
        ("qf_learning_rate=0.001", "override qf_learning_rate=0.001 is taken by none of the rows reinforce, sac_auto"),
        ("max_grad_norm=-1", "max_grad_norm=-1 is invalid: expected a positive number or None"),
    ],
    ids=["taken by no row", "rejected by a class"],
)
def test_a_bad_override_fails_before_anything_is_written(tmp_path, capsys, override, message):
    # Else the first would be dropped from every run in silence, the second would fail in every run on its own
    out = tmp_path / "out"
    assert main(["reproduce", "--rows", "reinforce", "sac_auto", "--out", str(out), "-p", override]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_unknown_row(capsys):
    assert main(["reproduce", "--rows", "reinforce", "dqn", "--dry-run"]) == 2
    assert "unknown rows ['dqn']" in capsys.readouterr().err


@pytest.mark.parametrize("preset", [None, "--xla_force_host_platform_device_count=1"])
def test_a_run_gives_jax_one_thread_unless_told_otherwise(preset):
    # JAX reads XLA_FLAGS when it starts: a fresh interpreter, where it has not
    import os
    import subprocess
    import sys

    env = {key: value for key, value in os.environ.items() if key != "XLA_FLAGS"}
    if preset is not None:
        env["XLA_FLAGS"] = preset
    code = (  # JAX imported where installed (reading the SBX engine's class imports it), not started: flags still apply
        "import contextlib, os, torch\n"
        "with contextlib.suppress(ImportError):\n    import jax\n"
        "from sb3_hopper.experiments.reproduce import one_thread\n"
        "one_thread()\nprint(torch.get_num_threads(), os.environ['XLA_FLAGS'])"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    assert out.split(maxsplit=1) == ["1", f"{preset or reproduce_module.XLA_ONE_THREAD}\n"]


def test_iqm_ci():
    iqm, low, high = iqm_ci([1.0, 2.0, 3.0, 4.0, 100.0])
    assert iqm == pytest.approx(3.0) and low <= iqm <= high
    assert iqm_ci([5.0]) == (5.0, 5.0, 5.0)


def test_runs_report_their_steps_to_the_progress_counter(tmp_path, monkeypatch):
    import multiprocessing

    counter = multiprocessing.Value("q", 0)
    monkeypatch.setattr(reproduce_module, "_STEPS", counter)
    protocol = Protocol(**{**ON_POLICY, "rows": ("one_step_ac",), "seeds": (0,), "timesteps": 1200})
    reproduce_module.train_run("one_step_ac", 0, protocol, tmp_path)
    assert 1000 <= counter.value <= 1200  # reported every 500 steps


def test_an_sb3_row_under_the_same_protocol(tmp_path):
    protocol = Protocol(**{**ON_POLICY, "rows": ("a2c",), "seeds": (0,)})
    (result,) = reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    assert result["row"] == "a2c" and result["evaluations"] == 3
    assert "SB3 A2C (its defaults)" in (tmp_path / "table.md").read_text()


def test_reproduce_on_envpool(tmp_path, capsys):
    pytest.importorskip("envpool")
    argv = ["reproduce", "--out", str(tmp_path), "--rows", "gae_reinforce", "a2c", "--seeds", "0", "--timesteps", "400"]
    argv += ["--eval-freq", "200", "--eval-episodes", "1", "--final-episodes", "2", "--workers", "1", "--vec-env", "envpool"]
    argv += ["-p", "n_critic_updates=1", "n_steps=100"]
    assert main(argv) == 0
    assert json.loads((tmp_path / "protocol.json").read_text())["vec_env"] == "envpool"
    for row in ("gae_reinforce", "a2c"):
        result = json.loads((tmp_path / "runs" / row / "seed0" / "result.json").read_text())
        assert result["evaluations"] == 3 and result["timesteps"] >= 400


def test_tuned_row_and_zoo_key_overrides(tmp_path):
    # A tuned row trains its own entry (8 envs, VecNormalize); -p overrides reach the zoo keys too
    protocol = Protocol(
        timesteps=256, eval_freq=128, eval_episodes=1, final_episodes=1, seeds=(0,),
        rows=("gae_reinforce_tuned",), extra={"n_envs": 2},
    )  # fmt: skip
    runs = reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    assert not any("error" in run for run in runs)
    run = tmp_path / "runs" / "gae_reinforce_tuned" / "seed0"
    assert (run / "best_model_vecnormalize.pkl").is_file()
    assert "REINFORCE with GAE, tuned (8 envs x 32 steps)" in (tmp_path / "table.md").read_text()
    from sb3_hopper.experiments.protocol import run_spec
    from sb3_hopper.run import build

    def model(row, protocol):
        return build(run_spec(row, 0, protocol))[2]

    assert model("gae_reinforce_tuned", protocol).env.num_envs == 2
    assert model("gae_reinforce_tuned", Protocol()).env.num_envs == 8  # the entry's own
    report = model("reinforce", Protocol(extra={"normalize": True}))
    assert report.get_vec_normalize_env() is not None


def test_the_final_score_is_the_mean_of_the_last_three_evaluations(results, tmp_path):
    # A copy of one finished run whose curve is replaced by a hand-made one: its best weights scored 100
    run = tmp_path / "runs" / "reinforce" / "seed0"
    run.mkdir(parents=True)
    result = {**json.loads((results / "runs" / "reinforce" / "seed0" / "result.json").read_text()), "performance": 100.0}
    (run / "config.yml").write_bytes((results / "runs" / "reinforce" / "seed0" / "config.yml").read_bytes())
    curve = [[0.0, 20.0], [100.0, 100.0], [70.0, 90.0], [80.0, 80.0], [60.0, 80.0]]  # 2 episodes an evaluation

    def write(curve):  # the curve, and result.json with its AUC (the table takes none that is not its curve's)
        np.savez(run / "evaluations.npz", timesteps=np.arange(5) * 200, results=np.array(curve), ep_lengths=np.ones((5, 2)))
        auc, normalized = curve_auc(np.arange(5) * 200, np.array(curve).mean(axis=1))
        made = {**result, "timesteps": 800, "auc": auc, "auc_normalized": normalized}  # a run of 800 steps
        (run / "result.json").write_text(json.dumps(made))

    write(curve)
    (loaded,) = load_runs(tmp_path)
    assert loaded["final"] == pytest.approx(np.mean([70, 90, 80, 80, 60, 80])) and loaded["kept"] is False  # 76.7 < 80
    assert loaded["best_eval_at"] == 200  # the second evaluation, the first with the best mean
    table = write_table(tmp_path)
    assert "| 77 ± 0 | 0/1 |" in table and "final" in (tmp_path / "results.csv").read_text().splitlines()[0]
    curve[2] = [90.0, 90.0]
    write(curve)
    assert load_runs(tmp_path)[0]["kept"] is True and "| 80 ± 0 | 1/1 |" in write_table(tmp_path)  # 80 = 0.8 x 100


TINY_ARGS = ["--rows", "reinforce", "--seeds", "0", "--timesteps", "400", "--eval-freq", "200", "--eval-episodes", "1",
             "--final-episodes", "2", "--workers", "1"]  # fmt: skip


@pytest.mark.parametrize("dry", [True, False], ids=["dry run", "run"])
def test_an_out_that_cannot_be_made_is_one_sentence_in_the_dry_run_as_in_the_run(tmp_path, capsys, dry):
    (tmp_path / "afile").write_text("a user's file\n")
    out = tmp_path / "afile" / "sub"
    assert main(["reproduce", *TINY_ARGS, "--out", str(out), *(["--dry-run"] if dry else [])]) == 2
    err = capsys.readouterr().err
    assert f"--out {out} cannot be made (Not a directory): give a folder that can be created" in err, err
    assert "Traceback" not in err and (tmp_path / "afile").read_text() == "a user's file\n"


def test_the_dry_run_refuses_a_folder_in_use_and_takes_redo_as_the_run_does(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["reproduce", *TINY_ARGS, "--out", str(out)]) == 0
    capsys.readouterr()
    with reproduce_module.folder_lock(out):  # another reproduction writing there
        assert main(["reproduce", *TINY_ARGS, "--out", str(out), "--dry-run"]) == 2
        assert "is being written by another reproduction (process" in capsys.readouterr().err
    # Another protocol: refused without --redo, planned with it (and nothing moved by the dry run)
    other = ["reproduce", *TINY_ARGS, "--eval-episodes", "2", "--out", str(out), "--dry-run"]
    assert main(other) == 2 and "a results folder of another protocol" in capsys.readouterr().err
    assert main([*other, "--redo"]) == 0
    printed = capsys.readouterr().out
    assert "1 run of" in printed and "would move to superseded/ (runs/reinforce/seed0)" in printed
    assert "1 run to do" in printed
    assert (out / "runs" / "reinforce" / "seed0" / "result.json").is_file() and not (out / "superseded").exists()


def test_a_stopped_run_of_another_protocol_moves_to_superseded_not_away(tmp_path, capsys):
    from envs import InterruptAt

    from sb3_hopper.experiments.protocol import run_spec
    from sb3_hopper.run import run

    made = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0,), "timesteps": 600, "checkpoint_freq": 200})
    work = tmp_path / "runs" / "reinforce" / ".seed0.tmp"
    with pytest.raises(KeyboardInterrupt):
        run(run_spec("reinforce", 0, made), work, callbacks=[InterruptAt(450)])
    assert (work / "checkpoint" / "checkpoint.json").is_file()
    # --redo under another protocol (or an entry edited since): the run starts anew, the stopped one is kept aside
    capsys.readouterr()
    reproduce_module.train_run("reinforce", 0, replace(made, eval_episodes=2), tmp_path)
    (kept,) = tmp_path.glob("superseded/*/reinforce/.seed0.tmp")
    said = f"warning: {work} holds a stopped run of another spec or entry (eval_episodes: 1 -> 2): it is moved to {kept}"
    assert said in capsys.readouterr().err  # the steps it had trained are not dropped without a word
    assert (kept / "checkpoint" / "checkpoint.json").is_file() and (kept / "interrupted.json").is_file()
    assert (tmp_path / "runs" / "reinforce" / "seed0" / "result.json").is_file() and not work.exists()


def test_the_dry_run_estimates_the_steps_left_to_a_stopped_run_and_none_to_a_whole_one(tmp_path, monkeypatch):
    from envs import InterruptAt

    from sb3_hopper.experiments.protocol import run_spec
    from sb3_hopper.run import run

    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0, 1), "timesteps": 600, "checkpoint_freq": 200})
    reproduce(replace(protocol, seeds=(1,)), tmp_path, workers=1, echo=lambda _: None)  # the folder, and seed 1 done
    work = tmp_path / "runs" / "reinforce" / ".seed0.tmp"
    with pytest.raises(KeyboardInterrupt):
        run(run_spec("reinforce", 0, protocol), work, callbacks=[InterruptAt(450)])
    stopped_at = json.loads((work / "checkpoint" / "checkpoint.json").read_text())["timesteps"]
    assert 0 < stopped_at < 600
    assert judge.steps_left(tmp_path, "reinforce", 0, protocol) == 600 - stopped_at
    assert judge.steps_left(tmp_path, "reinforce", 2, protocol) == 600  # nothing there
    # Of another protocol, the checkpoint is not resumed: the whole budget
    assert judge.steps_left(tmp_path, "reinforce", 0, replace(protocol, eval_episodes=2)) == 600
    monkeypatch.setattr(reproduce_module, "calibrate", lambda protocol: {"reinforce": 1.0})
    printed: list[str] = []
    reproduce_module.dry_run(protocol, tmp_path, workers=1, echo=printed.append)
    assert f"  reinforce seed 0: resumes from its checkpoint, {600 - stopped_at} steps to go" in printed
    minutes = round((600 - stopped_at) / 1.0 / 60)  # seed 1 is done; the whole budget would be 10 min
    assert f"estimated: ~{minutes} min of training on 1 worker (evaluations come on top)" in printed
    # A run stopped in its final evaluation (its checkpoint ends the training) needs none either: a real one (a
    # checkpoint's "finished" is not taken at its word, tests/test_checkpoint_faults.py)
    import signal

    import sb3_hopper.run as run_module

    def stopped(*args, **kwargs):
        raise run_module.Interrupted(signal.SIGTERM)

    with monkeypatch.context() as patch:
        patch.setattr(run_module, "evaluate_policy", stopped)
        with pytest.raises(run_module.Interrupted):
            run(run_spec("reinforce", 0, protocol), work, resume=judge.resumable)
    assert json.loads((work / "checkpoint" / "checkpoint.json").read_text())["finished"] is True
    assert judge.steps_left(tmp_path, "reinforce", 0, protocol) == 0
    printed.clear()
    reproduce_module.dry_run(protocol, tmp_path, workers=1, echo=printed.append)
    assert "  reinforce seed 0: trained, its final evaluation to do" in printed
    # A whole run left in its temporary folder needs no training
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    final = tmp_path / "runs" / "reinforce" / "seed0"
    final.rename(work)
    assert judge.steps_left(tmp_path, "reinforce", 0, protocol) == 0
    printed.clear()
    reproduce_module.dry_run(protocol, tmp_path, workers=1, echo=printed.append)
    assert "  reinforce seed 0: whole, to be renamed" in printed and "estimated: ~0 min" in printed[-1]


def test_a_whole_run_left_in_its_temporary_folder_is_taken_not_trained_again(tmp_path):
    # Its process stopped between writing result.json and the rename of .seedS.tmp to seedS
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0,)})
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    final = tmp_path / "runs" / "reinforce" / "seed0"
    before = (final / "result.json").read_text()
    final.rename(final.parent / ".seed0.tmp")
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    assert (final / "result.json").read_text() == before and not (final.parent / ".seed0.tmp").exists()
    # Of another protocol, it is not taken: that run is trained, the stopped one kept aside
    final.rename(final.parent / ".seed0.tmp")
    other = replace(protocol, eval_episodes=2)
    reproduce_module.train_run("reinforce", 0, other, tmp_path)
    assert json.loads((final / "result.json").read_text())["spec"]["eval_episodes"] == 2
    assert list(tmp_path.glob("superseded/*/reinforce/.seed0.tmp/result.json"))
    # Without its config.yml (its entry cannot be checked) it is no whole run, as in its run folder it would not be
    final.rename(final.parent / ".seed0.tmp")
    assert judge.whole_work(tmp_path, "reinforce", 0, other) is not None
    (final.parent / ".seed0.tmp" / "config.yml").unlink()
    assert judge.whole_work(tmp_path, "reinforce", 0, other) is None
    assert judge.steps_left(tmp_path, "reinforce", 0, other) == other.timesteps


def _nan_step(run):
    with np.load(run / "evaluations.npz") as curve:
        arrays = dict(curve)
    np.savez(run / "evaluations.npz", **{**arrays, "timesteps": arrays["timesteps"].astype(float) * [1, np.nan, 1]})


def _spec_garbage(run):
    result = json.loads((run / "result.json").read_text())
    (run / "result.json").write_text(json.dumps({**result, "spec": {**result["spec"], "options": "dummy"}}))


# Each made every reproduce fail (a RecursionError, an AttributeError in the spec's compare) or the table stop
CORRUPT = {
    "result.json nested too deep": (lambda run: (run / "result.json").write_text("[" * 100_000 + "]" * 100_000),
                                    "result.json is unreadable (ValueError: nested deeper than Python's stack"),
    "spec options a string": (_spec_garbage, "result.json: its spec's options is 'dummy'"),
    "a NaN timestep": (_nan_step, "evaluations.npz: its timesteps [0.0, nan, 400.0] are not counts of timesteps"),
}  # fmt: skip


@pytest.mark.parametrize("case", CORRUPT)
def test_a_corrupt_run_is_moved_aside_and_done_again(tmp_path, capsys, case):
    protocol = Protocol(**{**ON_POLICY, "rows": ("reinforce",), "seeds": (0, 1)})
    reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    run = tmp_path / "runs" / "reinforce" / "seed1"
    spoil, why = CORRUPT[case]
    spoil(run)
    kept = {path.name: path.read_bytes() for path in run.iterdir()}
    capsys.readouterr()
    assert main(["table", str(tmp_path)]) == 0 and f"runs/reinforce/seed1 is left out: {why}" in capsys.readouterr().err
    messages: list[str] = []
    runs = reproduce(protocol, tmp_path, workers=1, echo=messages.append)
    assert not any("error" in result for result in runs) and len(load_runs(tmp_path)) == 2
    assert any(f"seed1 is not a whole run ({why}" in message and "moved to superseded/" in message for message in messages)
    (aside,) = tmp_path.glob("superseded/*/reinforce/seed1")
    assert {path.name: path.read_bytes() for path in aside.iterdir()} == kept  # kept as it was
