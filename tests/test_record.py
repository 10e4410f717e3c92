"""sb3-hopper record: a GIF and an MP4 of a tiny run's best weights, a reproduce run folder, a GL backend that does not
load, an existing file kept. Frames are few and small: MuJoCo renders on the CPU where there is no GPU."""

import os
import subprocess
import sys

import numpy as np
import pytest

iio = pytest.importorskip("imageio.v3")

from helpers import hide_module  # noqa: E402

import sb3_hopper.cli as cli  # noqa: E402
from sb3_hopper.common.video import frame_stride  # noqa: E402

SMALL = ["--width", "64", "--height", "48"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run of `sb3-hopper train` on Hopper-v4, 300 steps, its observations normalised, one periodic evaluation."""
    log_dir = tmp_path_factory.mktemp("logs")
    argv = ["train", "gae_reinforce", "--env", "Hopper-v4", "--timesteps", "300", "--eval-freq", "200",
            "--eval-episodes", "1", "--final-eval-episodes", "1", "--log-dir", str(log_dir), "--verbose", "0",
            "--no-progress-bar", "-p", "n_critic_updates=1", "normalize=true"]  # fmt: skip
    assert cli.main(argv) == 0
    path = log_dir / "gae_reinforce_Hopper-v4_seed0"
    assert (path / "best_model.zip").is_file() and (path / "best_model_vecnormalize.pkl").is_file()
    return path


def exit_code(argv):
    """The exit status of ``sb3-hopper ARGV``: main's, or argparse's SystemExit's."""
    try:
        return cli.main(argv)
    except SystemExit as error:
        return error.code


def sb3_hopper(*argv, **env):
    """``sb3-hopper ARGV`` in a fresh process (MUJOCO_GL is read at mujoco's first import), with ``env`` changed
    (None: removed)."""
    environ = {**os.environ, **{key: value for key, value in env.items() if value is not None}}
    for key in [key for key, value in env.items() if value is None]:
        environ.pop(key, None)
    command = [sys.executable, "-m", "sb3_hopper.cli", *map(str, argv)]
    return subprocess.run(command, env=environ, capture_output=True, text=True, timeout=120)


def test_a_gif_of_the_best_weights(gl, run_dir, tmp_path, capsys, monkeypatch):
    loaded = []
    load = cli.VecNormalize.load
    monkeypatch.setattr(cli.VecNormalize, "load", lambda path, venv: loaded.append(path) or load(path, venv))
    out = tmp_path / "hopper.gif"
    assert cli.main(["record", str(run_dir), "--out", str(out), "--max-steps", "20", *SMALL]) == 0
    frames = iio.imread(out, index=None)
    # Hopper steps 125 times a second; a GIF frame every 5 steps (4 cs) plays that in real time
    assert frames.shape == (4, 48, 64, 3) and iio.immeta(out)["duration"] == 40
    assert any(not np.array_equal(frames[0], frame) for frame in frames[1:])
    assert [os.path.basename(path) for path in loaded] == ["best_model_vecnormalize.pkl"]  # the best weights' own
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"wrote {out}: 4 frames of 64x48 at 25 fps, {out.stat().st_size} bytes;")
    assert "(best_model.zip), returns " in line and "(the last cut after 20 steps in all)" in line
    assert not [path.name for path in tmp_path.iterdir() if path.name != out.name]  # no temporary file left


def test_the_camera_follows_the_body_unless_free(gl, run_dir, tmp_path, monkeypatch):
    made = []
    make = cli.ZooEntry.make_env
    monkeypatch.setattr(cli.ZooEntry, "make_env", lambda entry, *a, **k: made.append(entry.env_kwargs) or make(entry, *a, **k))
    for camera in ("track", "free"):
        argv = ["record", str(run_dir), "--out", str(tmp_path / f"{camera}.gif"), "--max-steps", "10", *SMALL]
        assert cli.main([*argv, *(["--camera", camera] if camera != "track" else [])]) == 0
    # gymnasium's default free camera stays where the episode starts; "track" is its models' camera on the body
    assert made[-1].get("camera_name") is None and any(kwargs.get("camera_name") == "track" for kwargs in made)
    track, free = (iio.imread(tmp_path / f"{camera}.gif", index=None) for camera in ("track", "free"))
    assert not np.array_equal(track[0], free[0])


def test_an_mp4_of_a_model_zip(gl, run_dir, tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2

    out = tmp_path / "hopper.mp4"
    argv = ["record", str(run_dir / "model.zip"), "--out", str(out), "--max-steps", "15", "--seed", "3", *SMALL]
    assert cli.main(argv) == 0
    with imageio.v2.get_reader(out, format="FFMPEG") as reader:
        assert reader.get_meta_data()["fps"] == 125 and reader.get_meta_data()["size"] == (64, 48)
        frames = list(reader.iter_data())  # not list(reader): its length is inf
    assert len(frames) == 15 and frames[0].shape == (48, 64, 3)
    assert any(not np.array_equal(frames[0], frame) for frame in frames[1:])
    assert "15 frames of 64x48 at 125 fps" in capsys.readouterr().out


def test_the_default_file_is_kept_unless_forced(gl, run_dir, capsys):
    out = run_dir / "video.gif"
    out.write_bytes(b"keep")
    argv = ["record", str(run_dir), "--seconds", "0.05", *SMALL]  # 7 steps: 2 frames
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "video.gif' exists" in err and "--force" in err and "Traceback" not in err
    assert out.read_bytes() == b"keep"
    assert cli.main([*argv, "--force"]) == 0
    assert iio.imread(out, index=None).shape == (2, 48, 64, 3)
    out.unlink()


def test_a_run_folder_of_reproduce(gl, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    pytest.importorskip("scipy")
    from sb3_hopper.experiments.reproduce import Protocol, reproduce

    protocol = Protocol(timesteps=200, eval_freq=100, eval_episodes=1, final_episodes=1, seeds=(0,), rows=("reinforce",),
                        extra={"n_critic_updates": 1})  # fmt: skip
    (result,) = reproduce(protocol, tmp_path, workers=1, echo=lambda _: None)
    assert "error" not in result
    run = tmp_path / "runs" / "reinforce" / "seed0"
    assert cli.main(["record", str(run), "--max-steps", "10", *SMALL]) == 0
    assert iio.imread(run / "video.gif", index=None).shape == (2, 48, 64, 3)
    assert "reinforce on Hopper-v4 (best_model.zip)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("env", "message"),
    [
        ({"MUJOCO_GL": "bogus"}, "MUJOCO_GL='bogus' is not a backend"),
        # A backend that cannot load on any machine: EGL with PyOpenGL told to use GLX
        ({"MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "glx"}, "MUJOCO_GL='egl' makes no OpenGL context here"),
    ],
)
def test_a_gl_backend_that_does_not_load_is_one_line(run_dir, tmp_path, env, message):
    done = sb3_hopper("record", run_dir, "--out", tmp_path / "x.gif", *SMALL, **env)
    lines = done.stderr.splitlines()  # the backend is tried before any env is built: not even gymnasium's warnings
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert len(lines) == 1 and message in lines[0] and "libEGL" in lines[0], done.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="MUJOCO_GL=egl is the default on Linux only")
def test_without_mujoco_gl_nor_a_display_egl_is_used(run_dir, tmp_path):
    out = tmp_path / "x.gif"
    done = sb3_hopper("record", run_dir, "--out", out, "--max-steps", "1", *SMALL, MUJOCO_GL=None, DISPLAY=None,
                      WAYLAND_DISPLAY=None)  # fmt: skip
    if done.returncode == 2 and "MUJOCO_GL='egl' makes no OpenGL context" in done.stderr:
        pytest.skip(f"no EGL here: {done.stderr.strip()}")
    assert done.returncode == 0, done.stderr
    assert iio.imread(out, index=None).shape == (1, 48, 64, 3)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--out", "x.avi"], "its suffix picks the format, .gif or .mp4"),
        (["--out", "x.mp4", "--width", "65"], "an MP4 needs an even --width and --height"),
        (["--max-steps", "5", "--seconds", "1"], "not allowed with argument"),
    ],
)
def test_bad_arguments_fail_before_anything_runs(argv, message, tmp_path, capsys):
    argv = [arg.replace("x.", f"{tmp_path}/x.") for arg in argv]
    assert exit_code(["record", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and not any(tmp_path.iterdir())


def test_an_mp4_without_the_extra_names_it(tmp_path, monkeypatch, capsys):
    hide_module(monkeypatch, "imageio_ffmpeg")
    assert cli.main(["record", str(tmp_path), "--out", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "sb3-hopper[video]"' in err and "imageio_ffmpeg" in err


def test_frame_stride_plays_in_real_time():
    assert frame_stride(125, 125) == 1 and frame_stride(125, 30) == 4  # an MP4: every step, or about 30 fps
    assert frame_stride(125, 125, gif=True) == 5  # Hopper, Walker2d: 4 cs a frame
    assert frame_stride(20, 20, gif=True) == 1  # HalfCheetah, Ant: 5 cs
    assert frame_stride(67, 67, gif=True) == 2  # Humanoid (dt 0.015): 3 cs
    assert frame_stride(125, 10, gif=True) == 15  # 12 cs, 8.3 fps: the nearest at or below 10 fps in whole cs
