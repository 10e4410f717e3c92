"""The report entries of zoo_configs/ equal the classes' defaults (the report's settings)."""

import inspect
from pathlib import Path

import pytest
import yaml

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce

CONFIGS = Path(__file__).parent.parent / "zoo_configs"
CLASSES = {"reinforce": Reinforce, "gae_reinforce": GAEReinforce, "one_step_ac": OneStepActorCritic}


@pytest.mark.parametrize("name", CLASSES)
@pytest.mark.parametrize("env_id", ["Hopper-v4", "Hopper-v5"])
def test_report_entry_matches_defaults(name, env_id):
    entry = yaml.safe_load((CONFIGS / f"{name}.yml").read_text())[env_id]
    assert entry.pop("n_timesteps") == 100_000 and entry.pop("policy") == "MlpPolicy"
    defaults = inspect.signature(CLASSES[name]).parameters
    for key, value in entry.items():
        assert isinstance(value, (int, float, bool)), f"{key}: {value!r} is not a number (missing !!float?)"
        assert defaults[key].default == value, key
