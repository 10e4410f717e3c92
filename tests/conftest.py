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
