"""Deterministic episodes of a model, rendered offscreen by MuJoCo and written as a GIF or an MP4 (``sb3-hopper record``).

MuJoCo renders without a window through an OpenGL backend that the environment variable ``MUJOCO_GL`` names:
``egl`` (libEGL: NVIDIA's driver on a GPU, Mesa's on the CPU), ``osmesa`` (libOSMesa, on the CPU) or ``glfw`` (a
hidden window: needs a display). :func:`offscreen_gl` picks ``egl`` where the variable is not set and there is no
display, and makes one context with the backend before any episode runs, so that a backend that does not load is one
line (:class:`GLError`), not a traceback from inside the first frame.

The variable is read twice. ``mujoco`` reads it once, when first imported (``mujoco.rendering.classic.gl_context``
picks ``mujoco.GLContext`` from it; an unknown value makes ``import mujoco`` itself fail). Gymnasium's MuJoCo renderer
reads it again each time it makes a context (``gymnasium.envs.mujoco.mujoco_rendering``) and imports the backend's
module then (``mujoco.egl``, which sets ``PYOPENGL_PLATFORM`` before PyOpenGL is imported). ``sb3-hopper`` imports
gymnasium but not mujoco when it starts (gymnasium's registry names the MuJoCo envs without importing them, and no env
is built before a command runs), so setting the variable first thing in ``record`` is early enough for both readers;
where mujoco was imported before (a caller of ``main`` that built a MuJoCo env), gymnasium's renderer, the one that
renders here, still reads the value set now.

Writers: imageio's pillow plugin for a GIF (imageio and pillow come with ``gymnasium[mujoco]``), its ffmpeg plugin for
an MP4 (``imageio-ffmpeg``, the ``video`` extra). An MP4's frames are written as they are rendered; pillow holds a GIF's
until it saves the file whole, at the end. Before any episode runs, :func:`check_writer` checks the writer and that the
file's folder takes a new file, and :func:`pick_camera` the camera.
"""

import contextlib
import errno
import gc
import importlib
import math
import os
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from sb3_hopper.common.extras import require

SUFFIXES = (".gif", ".mp4")
# The backends of gymnasium's MuJoCo renderer, and what each needs, for the message when it does not load
GL_BACKENDS = {
    "egl": "install libEGL (NVIDIA's driver, or Mesa's EGL: apt install libegl1) or set MUJOCO_GL=osmesa (libOSMesa)",
    "osmesa": "install libOSMesa (apt install libosmesa6) or set MUJOCO_GL=egl (libEGL: NVIDIA's driver or Mesa's)",
    "glfw": "glfw needs a display (DISPLAY): without one set MUJOCO_GL=egl (libEGL) or MUJOCO_GL=osmesa (libOSMesa)",
}
# A GIF's frame time is a whole number of centiseconds, and browsers show one under 2 cs for 10 cs
GIF_MIN_CENTISECONDS = 2
# --camera's special value: gymnasium's free camera, which stays where the episode starts (it wins over a model's
# camera of that name); and the camera of gymnasium's MuJoCo locomotion models that follows the body, the default
FREE_CAMERA = "free"
TRACK_CAMERA = "track"


class GLError(ValueError):
    """
    No OpenGL context for MuJoCo's offscreen rendering: ``MUJOCO_GL`` names no backend, or its backend does not load
    here. A setup to fix, not a bug: the message names the value and what to install or set.
    """


@contextlib.contextmanager
def _quiet_unraisable() -> Iterator[None]:
    """
    Drop the errors of ``__del__`` methods meanwhile: a backend that fails halfway (``mujoco.osmesa``'s ``GLContext``
    without libOSMesa) fails again when its object is collected, which Python would print on stderr.
    """
    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        yield
    finally:
        gc.collect()
        sys.unraisablehook = hook


def _make_context(backend: str, width: int, height: int) -> None:
    """Make, make current and free one OpenGL context of ``backend``, as gymnasium's renderer makes it."""
    import mujoco  # noqa: F401  (its first import reads MUJOCO_GL: an unknown value fails here)

    module = importlib.import_module(f"mujoco.{backend}")
    if backend == "glfw":
        import glfw

        # mujoco.glfw makes a window whether or not GLFW started (without a display: a null window)
        if not glfw.init():
            raise RuntimeError("GLFW did not initialise")
    context = module.GLContext(width, height)
    try:
        context.make_current()
    finally:
        context.free()


def offscreen_gl(width: int, height: int) -> str:
    """
    Make sure MuJoCo can render offscreen: where ``MUJOCO_GL`` is not set (or empty) and there is no display (no
    ``DISPLAY`` nor ``WAYLAND_DISPLAY``) on Linux, set ``MUJOCO_GL=egl``; then make one ``width`` x ``height`` OpenGL
    context with the backend it names. Call it before the first MuJoCo env is built (the module docstring says why).

    :param width: frame width in pixels
    :param height: frame height in pixels
    :return: the backend, or ``""`` where ``MUJOCO_GL`` stays unset (a display, or not Linux: gymnasium tries glfw,
        egl and osmesa in turn at the first frame)
    :raises GLError: ``MUJOCO_GL`` names no backend of gymnasium's renderer, or its backend makes no context here
    """
    if not os.environ.get("MUJOCO_GL"):
        os.environ.pop("MUJOCO_GL", None)  # gymnasium reads an empty value as a backend's name
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            os.environ["MUJOCO_GL"] = "egl"
    backend = os.environ.get("MUJOCO_GL")
    if backend is None:
        return ""
    if backend not in GL_BACKENDS:
        raise GLError(
            f"MUJOCO_GL={backend!r} is not a backend of gymnasium's MuJoCo renderer: set MUJOCO_GL=egl (libEGL: "
            "NVIDIA's driver or Mesa's), MUJOCO_GL=osmesa (libOSMesa) or MUJOCO_GL=glfw (a display)"
        )
    failure = None
    with _quiet_unraisable(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # GLFW's errors come as warnings, before the one we raise
        try:
            _make_context(backend, width, height)
        except Exception as error:  # whatever the backend's loader met (ImportError, OSError, PyOpenGL's own)
            failure = f"{type(error).__name__}: {error}"
    if failure is not None:
        raise GLError(f"MUJOCO_GL={backend!r} makes no OpenGL context here ({failure}): {GL_BACKENDS[backend]}")
    return backend


def check_writer(path: Path, width: int, height: int) -> None:
    """
    Check that ``path`` can be written, before any episode runs: its suffix is ``.gif`` or ``.mp4``, the writer of
    that format imports, an MP4's frames have even sides (H.264's 4:2:0 colour halves both), and its folder takes a
    new file (:func:`check_folder`).

    :raises ValueError: another suffix, or an MP4 of odd sides
    :raises ImportError: the format's writer is not installed (the message names the ``video`` extra)
    :raises OSError: the folder takes no new file
    """
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"--out {str(path)!r}: its suffix picks the format, .gif or .mp4 (got {suffix or 'none'!r})")
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise ValueError(f"an MP4 needs an even --width and --height (H.264's 4:2:0 colour), got {width}x{height}")
    if suffix == ".gif":
        require(("PIL", "imageio.v3"), "video", "a GIF")
    else:
        require(("imageio_ffmpeg", "imageio.v2"), "video", "an MP4")
    check_folder(path)


def check_folder(path: Path) -> None:
    """
    Check that the file ``path`` can be made: a file is made and removed in its folder, or where that folder is missing
    in the nearest one above it that exists (where it would be made). Without this check a read-only folder was found
    only when the file was saved, after every episode, by the writer (pillow saves a GIF whole at the end; ffmpeg
    prints its own lines).

    :raises OSError: the folder takes no new file (read-only, not a folder): one line naming ``--out`` and the folder
    """
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        handle, name = tempfile.mkstemp(prefix=f".{path.name}.probe.", dir=folder)
        os.close(handle)
        os.unlink(name)
    except OSError as error:
        cause = f"[Errno {error.errno}] {error.strerror}" if error.errno else str(error)
        raise OSError(f"--out {str(path)!r} cannot be written: {folder} takes no new file ({cause}); give --out in a "
                      "folder you can write") from None  # fmt: skip


def camera_names(env_id: str, env_kwargs: dict[str, Any]) -> list[str | None]:
    """The cameras of the MuJoCo model of ``env_id`` (made with ``env_kwargs``, not rendered), by id; None: one that
    has no name."""
    import mujoco

    env = gym.make(env_id, **env_kwargs)
    try:
        model = env.unwrapped.model  # type: ignore[attr-defined]
        return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, index) for index in range(model.ncam)]
    finally:
        env.close()


def pick_camera(camera: str | None, env_id: str, names: list[str | None]) -> str | None:
    """
    The ``camera_name`` to render ``env_id`` from, checked against its model's cameras ``names``
    (:func:`camera_names`): ``camera`` where the model has one of that name; None, the free camera, for
    :data:`FREE_CAMERA`, or where ``camera`` is None (not asked for) and the model has no :data:`TRACK_CAMERA`; else
    :data:`TRACK_CAMERA`. Gymnasium renders an unknown name from the free camera, without a word: here it is refused.

    :raises ValueError: the model has no camera ``camera``: the sentence names the value and the model's cameras
    """
    named = [name for name in names if name]
    if camera is None:
        return TRACK_CAMERA if TRACK_CAMERA in named else None
    if camera == FREE_CAMERA:
        return None
    if camera in named:
        return camera
    unnamed = len(names) - len(named)
    others = f" (and {unnamed} without a name)" if unnamed else ""
    if named:
        cameras = f": its cameras are {', '.join(map(repr, named))}{others}, and {FREE_CAMERA!r} is gymnasium's free camera"
    else:
        kind = f" with a name{others}" if unnamed else ""
        cameras = f", which has no camera{kind}: give --camera {FREE_CAMERA} (gymnasium's free camera) or leave it out"
    raise ValueError(f"--camera {camera!r} is not a camera of {env_id}'s model{cameras}")


def is_mujoco(env_id: str) -> bool:
    """Whether the registered env ``env_id`` is one of gymnasium's MuJoCo envs (imports mujoco)."""
    from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

    entry_point = gym.spec(env_id).entry_point
    creator = gym.envs.registration.load_env_creator(entry_point) if isinstance(entry_point, str) else entry_point
    return isinstance(creator, type) and issubclass(creator, MujocoEnv)


def frame_stride(render_fps: float, fps: float, gif: bool = False) -> int:
    """
    Every how many env steps a frame is kept, so that the file plays in real time at about ``fps`` frames a second
    (exactly ``render_fps / stride``): ``round(render_fps / fps)``, at least 1. A GIF's frame time is a whole number of
    centiseconds, 2 at least: for a GIF, the smallest stride from there on whose frame time is one (to 1 %), so that
    it plays in real time too (Hopper, ``render_fps`` 125: every 5th step, 4 cs a frame, 25 fps).

    :param render_fps: the env's ``metadata["render_fps"]``, its steps a second of simulated time
    :param fps: the frame rate asked for
    :param gif: whether the file is a GIF
    """
    stride = max(1, round(render_fps / fps))
    if not gif:
        return stride
    stride = max(stride, math.ceil(GIF_MIN_CENTISECONDS * render_fps / 100 - 1e-9))
    for candidate in range(stride, stride + 100):
        centiseconds = 100 * candidate / render_fps
        if abs(centiseconds - round(centiseconds)) <= 0.01 * centiseconds:
            return candidate
    return stride  # no whole frame time near: the GIF plays a little fast or slow


@contextlib.contextmanager
def _writer(path: Path, render_fps: float, stride: int) -> Iterator[Callable[[np.ndarray], Any]]:
    """A function that appends a frame to the file ``path``, a GIF or an MP4 by its suffix, written whole on exit."""
    if path.suffix.lower() == ".gif":
        iio = require(("PIL", "imageio.v3"), "video", "a GIF")
        duration = 10 * round(100 * stride / render_fps)  # ms, whole centiseconds (frame_stride made it one)
        gif = iio.imopen(path, "w", plugin="pillow", extension=".gif")
        try:
            yield lambda frame: gif.write(frame, is_batch=False, duration=duration, loop=0)
            gif.close()  # pillow saves the GIF whole here
        except BaseException:
            # Pillow's plugin holds the frames until it saves them; a save that failed (a full disk) would be tried
            # again when the plugin is collected, an "Exception ignored" traceback after our line: drop them first
            pending = getattr(gif, "images_to_write", None)
            if isinstance(pending, list):
                pending.clear()
            with contextlib.suppress(Exception):
                gif.close()
            raise
    else:
        imageio = require(("imageio_ffmpeg", "imageio.v2"), "video", "an MP4")
        try:
            # macro_block_size=1: the frames as rendered (imageio's default 16 would resize them, with a warning)
            with imageio.get_writer(path, format="FFMPEG", mode="I", fps=render_fps / stride, macro_block_size=1) as file:
                yield file.append_data
        except OSError as error:
            if "FFMPEG COMMAND" not in str(error):
                raise
            # imageio-ffmpeg's is the command and an empty "stderr" over many lines; ffmpeg printed its reason already
            first = str(error).splitlines()[0]
            raise OSError(errno.EPIPE, f"ffmpeg took no more frames ({first}; its own lines are above)") from None
        if not path.is_file():  # ffmpeg ended without a file (its lines are above); imageio-ffmpeg does not check
            raise OSError(errno.ENOENT, "ffmpeg wrote no file (its own lines are above)")


def _frame(env: VecEnv) -> np.ndarray:
    image = env.get_images()[0]
    if image is None:
        raise ValueError("the env renders no image: build it with render_mode='rgb_array'")
    return image


@dataclass
class Recording:
    """
    What :func:`record` wrote.

    :param frames: frames in the file
    :param fps: its frame rate (the env's ``render_fps`` over ``stride``: real time)
    :param stride: a frame every ``stride`` env steps
    :param steps: env steps taken
    :param returns: the episodes' returns, the last one's so far where ``cut``
    :param cut: whether the last episode was cut short by ``max_steps`` or ``seconds``
    """

    frames: int
    fps: float
    stride: int
    steps: int
    returns: list[float]
    cut: bool


def record(
    model: Any,
    env: VecEnv,
    path: Path,
    episodes: int = 1,
    max_steps: int | None = None,
    seconds: float | None = None,
    fps: float | None = None,
) -> Recording:
    """
    Run ``episodes`` deterministic episodes of ``model`` on ``env`` and write their frames to ``path``, a GIF or an MP4
    by its suffix: the frame before each kept step (:func:`frame_stride`), so the file plays in real time. Call
    :func:`offscreen_gl` before ``env`` is built.

    :param model: an SB3 model (its ``predict``)
    :param env: one env (a VecEnv of one) made with ``render_mode="rgb_array"``, its ``VecNormalize`` frozen
    :param path: the file to write (written as the frames come: write it to a temporary name)
    :param episodes: episodes to run
    :param max_steps: stop after this many env steps in all (None: at the episodes' end)
    :param seconds: stop after this many seconds of simulated time, ``seconds * render_fps`` steps (None: no bound)
    :param fps: the frame rate asked for (None: the env's ``render_fps``, a frame every step; a GIF: the nearest below
        at which it plays in real time)
    :raises GLError: the first frame could not be rendered (no OpenGL backend loads)
    """
    render_fps = float(env.get_attr("metadata")[0]["render_fps"])  # the env's (a VecEnvWrapper's own has none)
    stride = frame_stride(render_fps, fps or render_fps, gif=path.suffix.lower() == ".gif")
    bounds = [bound for bound in (max_steps, math.ceil(seconds * render_fps) if seconds else None) if bound is not None]
    limit = min(bounds) if bounds else None
    returns: list[float] = []
    frames, steps, episode_return, cut = 0, 0, 0.0, False
    observation = env.reset()
    failure = None
    with _quiet_unraisable(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            first = _frame(env)  # gymnasium's renderer makes its OpenGL context here
        except Exception as error:
            failure = f"{type(error).__name__}: {error}"
    if failure is not None:
        backend = os.environ.get("MUJOCO_GL")
        needs = GL_BACKENDS.get(backend or "", "set MUJOCO_GL=egl (libEGL) or MUJOCO_GL=osmesa (libOSMesa)")
        raise GLError(f"MUJOCO_GL={backend!r}: MuJoCo rendered no frame ({failure}): {needs}")
    with _writer(path, render_fps, stride) as write:
        while True:
            if steps % stride == 0:
                write(first if steps == 0 else _frame(env))
                frames += 1
            action, _ = model.predict(observation, deterministic=True)
            observation, rewards, dones, infos = env.step(action)
            steps += 1
            episode_return += float(rewards[0])  # the env's reward: VecNormalize, if any, is frozen and leaves it
            if dones[0]:
                # Monitor's return where it wraps the env (before any env_wrapper's reward), as evaluate_policy counts
                returns.append(float(infos[0]["episode"]["r"]) if "episode" in infos[0] else episode_return)
                episode_return = 0.0
                if len(returns) == episodes:
                    break
            if limit is not None and steps >= limit:
                if not dones[0]:  # an episode under way: its return so far
                    returns.append(episode_return)
                    cut = True
                break
    return Recording(frames=frames, fps=render_fps / stride, stride=stride, steps=steps, returns=returns, cut=cut)
