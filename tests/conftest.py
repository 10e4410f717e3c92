import os
import warnings

import pytest
import torch as th


@pytest.fixture(autouse=True)
def _quiet_and_single_threaded():
    # Small MLPs: one thread is as fast and keeps parallel test workers from competing
    th.set_num_threads(1)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is out of date.*")
        yield


@pytest.fixture(scope="module", autouse=True)
def _mujoco_gl():
    """`record` sets MUJOCO_GL=egl where it is unset and there is no display: put back what was there after."""
    before = os.environ.get("MUJOCO_GL")
    yield
    if before is None:
        os.environ.pop("MUJOCO_GL", None)
    else:
        os.environ["MUJOCO_GL"] = before


@pytest.fixture(scope="module")
def gl(_mujoco_gl):
    """The backend MuJoCo renders with here; the tests that render are skipped where none loads."""
    from sb3_hopper.common.video import GLError, offscreen_gl

    try:
        return offscreen_gl(64, 48)
    except GLError as error:
        pytest.skip(str(error))
