"""The package as installed: one version, the command's --version, its licence in the metadata."""

import importlib.metadata
from pathlib import Path

import pytest

import sb3_hopper
from sb3_hopper.cli import main

ROOT = Path(__file__).parent.parent


def test_the_installed_version_is_the_packages():
    # A stale editable install (pyproject or __version__ changed since `pip install -e .`) fails here
    assert sb3_hopper.__version__ == importlib.metadata.version("sb3-hopper")


def test_pyproject_reads_the_version_from_the_package():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in pyproject["project"] and "version" in pyproject["project"]["dynamic"]
    assert pyproject["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "sb3_hopper.__version__"}


def test_version_flag_prints_the_name_and_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out == f"sb3-hopper {sb3_hopper.__version__}\n"


def test_the_metadata_names_the_licence_and_its_file():
    metadata = importlib.metadata.metadata("sb3-hopper")
    assert metadata["License-Expression"] == "MIT"
    assert metadata.get_all("License-File") == ["LICENSE"]
    assert not [name for name in metadata.get_all("Classifier") or [] if name.startswith("License ::")]
    assert "MIT License" in (ROOT / "LICENSE").read_text()
