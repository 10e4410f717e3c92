"""Nothing scored silently wrong: the inputs of `evaluate` and `record` that would give another number or another picture
than the run's own are refused in one line (exit 2) before anything is scored or rendered, unless asked for on purpose.

A run that normalizes its observations without its VecNormalize statistics, an unknown `--camera`, a `--out` that
cannot be written, an env id with a namespace (`phys2d/CartPole-v1`) in the run folder's name.
"""

import errno
import gc
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
from envs import CountingEnv
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_hopper import cli

SMALL = ["--width", "64", "--height", "48"]
TRAIN = ["--eval-freq", "0", "--final-eval-episodes", "2", "--no-progress-bar", "--verbose", "0"]
NAMESPACED = "testns/Counting-v0"
if NAMESPACED not in gym.envs.registry:
    gym.register(id=NAMESPACED, entry_point=CountingEnv, max_episode_steps=10)


def exit_code(argv):
    """The exit status of ``sb3-hopper ARGV``: main's, or argparse's SystemExit's."""
    try:
        return cli.main([str(arg) for arg in argv])
    except SystemExit as error:
        return error.code


def our_lines(err):
    """stderr's lines, gymnasium's "Hopper-v4 is out of date" (a warning and its source line) left out."""
    return [line for line in err.splitlines() if "out of date" not in line and "logger.deprecation" not in line]


@pytest.fixture(scope="module")
def hopper(tmp_path_factory):
    """A run of `train` on Hopper-v4 that normalizes its observations: 300 steps, one periodic evaluation."""
    log_dir = tmp_path_factory.mktemp("logs")
    argv = ["train", "gae_reinforce", "--env", "Hopper-v4", "--timesteps", "300", "--eval-freq", "200",
            "--eval-episodes", "1", "--final-eval-episodes", "1", "--log-dir", log_dir, "--verbose", "0",
            "--no-progress-bar", "-p", "n_critic_updates=1", "normalize=true"]  # fmt: skip
    assert exit_code(argv) == 0
    path = log_dir / "gae_reinforce_Hopper-v4_seed0"
    assert all((path / name).is_file() for name in ("vecnormalize.pkl", "best_model_vecnormalize.pkl", "best_model.zip"))
    return path


def copy_without(run, tmp_path, *names):
    """A copy of the run folder ``run`` without the files ``names``."""
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    for name in names:
        (copy / name).unlink()
    return copy


# (what is given, the statistics file removed, the model it belongs to)
MISSING = [
    ("", "vecnormalize.pkl", "model.zip"),
    ("best_model.zip", "best_model_vecnormalize.pkl", "best_model.zip"),
    ("model.zip", "vecnormalize.pkl", "model.zip"),
]


@pytest.mark.parametrize(("given", "missing", "model"), MISSING)
def test_evaluate_of_a_run_that_normalizes_without_its_statistics_is_refused(hopper, tmp_path, capsys, given, missing,
                                                                             model):  # fmt: skip
    run = copy_without(hopper, tmp_path, missing)
    assert exit_code(["evaluate", run / given if given else run, "--episodes", "1"]) == 2
    captured = capsys.readouterr()
    lines = our_lines(captured.err)
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert str(run / missing) in lines[0] and str(run / model) in lines[0] and "--raw-observations" in lines[0]
    assert "over 1 episodes" not in captured.out  # nothing scored


# `record` of a run folder renders its best weights
@pytest.mark.parametrize(
    ("given", "missing", "model"),
    [("", "best_model_vecnormalize.pkl", "best_model.zip"), ("model.zip", "vecnormalize.pkl", "model.zip")],
)
def test_record_of_a_run_that_normalizes_without_its_statistics_is_refused(gl, hopper, tmp_path, capsys, monkeypatch,
                                                                           given, missing, model):  # fmt: skip
    run = copy_without(hopper, tmp_path, missing)
    rendered = []
    monkeypatch.setattr(cli.video, "record", lambda *args, **kwargs: rendered.append(args))
    out = tmp_path / "x.gif"
    assert exit_code(["record", run / given if given else run, "--out", out, "--max-steps", "5", *SMALL]) == 2
    err = capsys.readouterr().err
    lines = our_lines(err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert str(run / missing) in lines[0] and str(run / model) in lines[0] and "--raw-observations" in lines[0]
    assert not rendered and not out.exists()


def test_raw_observations_on_purpose_are_said_and_scored_raw(hopper, tmp_path, capsys, monkeypatch):
    envs, loaded = [], []
    evaluate = cli._evaluate
    monkeypatch.setattr(cli, "_evaluate", lambda model, env, *a, **k: envs.append(env) or evaluate(model, env, *a, **k))
    load = cli.VecNormalize.load
    monkeypatch.setattr(cli.VecNormalize, "load", lambda path, venv: loaded.append(path) or load(path, venv))
    run = copy_without(hopper, tmp_path, "vecnormalize.pkl")
    for path in (run, hopper):  # without its statistics, and with them: raw either way
        assert exit_code(["evaluate", path, "--episodes", "1", "--raw-observations"]) == 0
        captured = capsys.readouterr()
        lines = our_lines(captured.err)
        assert len(lines) == 1 and "warning" in lines[0] and "--raw-observations" in lines[0], captured.err
        assert "raw observations" in lines[0] and "not the run's score" in lines[0]
        assert captured.out.strip().splitlines()[-1].endswith("over 1 episodes, on raw observations (--raw-observations)")
    assert not loaded and not any(isinstance(env, VecNormalize) for env in envs)
    # Without the flag, the statistics are the model's own
    assert exit_code(["evaluate", hopper, "--episodes", "1"]) == 0
    assert [Path(path).name for path in loaded] == ["vecnormalize.pkl"] and isinstance(envs[-1], VecNormalize)
    assert "raw observations" not in capsys.readouterr().out


def test_record_takes_raw_observations_on_purpose(gl, hopper, tmp_path, capsys):
    run = copy_without(hopper, tmp_path, "best_model_vecnormalize.pkl")
    out = tmp_path / "raw.gif"
    assert exit_code(["record", run, "--out", out, "--max-steps", "5", "--raw-observations", *SMALL]) == 0
    captured = capsys.readouterr()
    lines = our_lines(captured.err)
    assert len(lines) == 1 and "--raw-observations" in lines[0], captured.err
    assert out.is_file() and "on raw observations (--raw-observations)" in captured.out


def test_a_run_that_does_not_normalize_reads_no_statistics(hopper, tmp_path, capsys, monkeypatch):
    # Its config.yml is the record: a statistics file beside a model trained on raw observations is not applied to it
    run = tmp_path / "run"
    shutil.copytree(hopper, run)
    config = run / "config.yml"
    config.write_text(config.read_text().replace("  normalize: true\n", "  normalize: false\n"))
    loaded = []
    monkeypatch.setattr(cli.VecNormalize, "load", lambda path, venv: loaded.append(path))
    assert exit_code(["evaluate", run, "--episodes", "1"]) == 0
    assert not loaded and "warning" not in capsys.readouterr().err
    for name in ("vecnormalize.pkl", "best_model_vecnormalize.pkl"):
        (run / name).unlink()
    assert exit_code(["evaluate", run, "--episodes", "1"]) == 0


@pytest.mark.parametrize("camera", ["bogus", "Track", "-1"])
def test_an_unknown_camera_is_one_sentence_before_any_rendering(gl, hopper, tmp_path, capsys, monkeypatch, camera):
    rendered = []
    monkeypatch.setattr(cli.video, "record", lambda *args, **kwargs: rendered.append(args))
    out = tmp_path / "x.gif"
    assert exit_code(["record", hopper, "--out", out, "--camera", camera, "--max-steps", "5", *SMALL]) == 2
    err = capsys.readouterr().err
    lines = our_lines(err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert f"--camera {camera!r}" in lines[0] and "Hopper-v4" in lines[0] and "track" in lines[0] and "free" in lines[0]
    assert not rendered and not out.exists()


@pytest.fixture(scope="module")
def no_camera(tmp_path_factory):
    """A run on InvertedPendulum-v4, whose MuJoCo model has no camera (300 steps)."""
    folder = tmp_path_factory.mktemp("pendulum")
    config = folder / "entry.yml"
    config.write_text("InvertedPendulum-v4:\n  n_timesteps: 300\n  policy: 'MlpPolicy'\n")
    argv = ["train", "reinforce", "--env", "InvertedPendulum-v4", "--config", config, "--timesteps", "300",
            "--log-dir", folder / "logs", *TRAIN]  # fmt: skip
    assert exit_code(argv) == 0
    return folder / "logs" / "reinforce_InvertedPendulum-v4_seed0"


@pytest.mark.filterwarnings("ignore:.*InvertedPendulum-v4 is out of date")
def test_a_model_without_the_track_camera_renders_from_the_free_one_unless_a_camera_is_asked(gl, no_camera, tmp_path,
                                                                                             capsys):  # fmt: skip
    out = tmp_path / "x.gif"
    assert exit_code(["record", no_camera, "--out", out, "--camera", "track", "--max-steps", "5", *SMALL]) == 2
    line = capsys.readouterr().err.strip()
    assert "--camera 'track'" in line and "InvertedPendulum-v4" in line and "has no camera" in line and "free" in line
    assert not out.exists()
    assert exit_code(["record", no_camera, "--out", out, "--max-steps", "5", *SMALL]) == 0  # the default: free there
    assert out.is_file() and capsys.readouterr().out.strip().endswith("from the free camera")


def test_the_camera_is_said(gl, hopper, tmp_path, capsys):
    assert exit_code(["record", hopper, "--out", tmp_path / "x.gif", "--max-steps", "5", *SMALL]) == 0
    assert capsys.readouterr().out.strip().endswith("from camera track")


def without_root_override():
    """A command prefix under which a folder of mode 555 is read-only: none for a user, root without its override of
    file permissions (setpriv); the test is skipped where neither."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        pytest.skip("root writes into a read-only folder, and setpriv is not here to drop that")
    return ["setpriv", "--bounding-set", "-dac_override,-dac_read_search"]


@pytest.mark.parametrize("out", ["x.gif", "x.mp4", "sub/x.gif"])
def test_record_into_a_read_only_folder_is_one_line_and_leaves_nothing(hopper, tmp_path, out):
    if out.endswith(".mp4"):
        pytest.importorskip("imageio_ffmpeg")
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    prefix = without_root_override()
    try:
        if subprocess.run([*prefix, "touch", str(folder / "probe")], capture_output=True).returncode == 0:
            pytest.skip("the folder of mode 555 is writable here")
        # 20 steps: four GIF frames (a GIF of two or more frames is what imageio's pillow plugin saved again at exit)
        command = [*prefix, sys.executable, "-m", "sb3_hopper.cli", "record", str(hopper), "--out", str(folder / out),
                   "--max-steps", "20", *SMALL]  # fmt: skip
        done = subprocess.run(command, capture_output=True, text=True, timeout=120)
        left = sorted(path.name for path in folder.iterdir())
    finally:
        folder.chmod(0o755)
    lines = our_lines(done.stderr)
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr and "FFMPEG" not in done.stderr
    assert str(folder) in lines[0] and "Permission denied" in lines[0] and "--out" in lines[0]
    assert left == []


def test_a_file_that_fails_while_written_is_one_line_and_leaves_nothing(gl, hopper, tmp_path, capsys, monkeypatch):
    from PIL import Image

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Image.Image, "save", full)
    unraisable = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    out = tmp_path / "new" / "x.gif"
    assert exit_code(["record", hopper, "--out", out, "--max-steps", "20", *SMALL]) == 2
    gc.collect()
    err = capsys.readouterr().err
    lines = our_lines(err)
    assert len(lines) == 1 and "No space left on device" in lines[0] and str(out) in lines[0], err
    assert not unraisable, [str(item.exc_value) for item in unraisable]  # imageio's saving again at exit: a traceback
    assert list(tmp_path.iterdir()) == []  # no temporary file, no folder made for it


@pytest.mark.filterwarnings("ignore:.*render_mode='rgb_array' that is not in the possible render_modes")  # SB3's
@pytest.mark.parametrize("env_id", [NAMESPACED, "phys2d/CartPole-v1"])
def test_an_env_id_with_a_namespace_trains_into_one_folder_and_is_found_again(env_id, tmp_path, capsys):
    if env_id != NAMESPACED:  # gymnasium's, where it is registered and builds as SB3 builds it (render_mode rgb_array)
        try:
            make_vec_env(env_id, n_envs=1).close()
        except Exception as error:  # not registered, JAX or pygame missing
            pytest.skip(f"{env_id} does not build here: {error}".strip())
    config = tmp_path / "entry.yml"
    config.write_text(f"{env_id}:\n  n_timesteps: 300\n  policy: 'MlpPolicy'\n")
    log_dir = tmp_path / "logs"
    argv = ["train", "reinforce", "--env", env_id, "--config", config, "--timesteps", "300", "--log-dir", log_dir, *TRAIN]
    assert exit_code(argv) == 0, capsys.readouterr().err
    name = f"reinforce_{env_id.replace('/', '+')}_seed0"
    assert [path.name for path in log_dir.iterdir()] == [name]
    run = log_dir / name
    assert (run / "model.zip").is_file() and f"run saved in {run}" in capsys.readouterr().out
    assert exit_code(argv) == 0  # a second run of the same name: NAME_2, beside it
    assert sorted(path.name for path in log_dir.iterdir()) == [name, f"{name}_2"]
    capsys.readouterr()
    assert exit_code(["evaluate", run, "--episodes", "2"]) == 0  # the env from config.yml, not from the folder's name
    assert f"reinforce on {env_id}: " in capsys.readouterr().out


def test_an_env_id_that_climbs_out_of_the_log_dir_makes_no_folder_outside_it(tmp_path, capsys):
    log_dir = tmp_path / "logs"
    argv = ["train", "reinforce", "--env", "../../evil-v0", "--log-dir", log_dir, *TRAIN]
    assert exit_code(argv) == 2
    err = capsys.readouterr().err
    assert "no entry for '../../evil-v0'" in err and "Traceback" not in err, err
    assert [path.name for path in tmp_path.iterdir()] == ["logs"] and not any(log_dir.iterdir())


# An ffmpeg that cannot open its output (as in a folder that turned read-only, or a disk gone): the real one, told to
# write into a folder that does not exist
FAILING_FFMPEG = """#!{python}
import os, sys
argv = sys.argv[1:]
if "-i" in argv:  # the recording, not imageio-ffmpeg's questions (its encoders, its version)
    argv[-1] = os.path.join(os.path.dirname(argv[-1]), "no-such-folder", "x.mp4")
os.execv({ffmpeg!r}, [{ffmpeg!r}, *argv])
"""


@pytest.mark.parametrize(("steps", "message"), [(1, "ffmpeg wrote no file"), (300, "ffmpeg took no more frames")])
def test_an_mp4_that_ffmpeg_cannot_write_is_one_line_and_leaves_nothing(gl, hopper, tmp_path, capsys, monkeypatch, steps,
                                                                        message):  # fmt: skip
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    from imageio_ffmpeg import _io

    fake = tmp_path.parent / f"{tmp_path.name}-ffmpeg"
    fake.write_text(FAILING_FFMPEG.format(python=sys.executable, ffmpeg=imageio_ffmpeg.get_ffmpeg_exe()))
    fake.chmod(0o755)
    monkeypatch.setattr(_io, "get_ffmpeg_exe", lambda: str(fake))
    out = tmp_path / "new" / "x.mp4"
    assert exit_code(["record", hopper, "--out", out, "--max-steps", steps, *SMALL]) == 2
    err = capsys.readouterr().err  # ffmpeg's own lines go to the process's stderr, not through Python's
    lines = our_lines(err)
    assert len(lines) == 1 and message in lines[0] and str(out) in lines[0], err
    assert "FFMPEG COMMAND" not in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
