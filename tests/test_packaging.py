"""What a plain (not editable) install carries: the zoo configs as package data."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import sb3_gaits
from sb3_gaits.zoo import CONF_FILE, ZOO_CONFIGS

REPO = Path(__file__).resolve().parents[1]


def test_the_default_conf_file_is_found_in_the_package():
    assert CONF_FILE.is_file()
    assert ZOO_CONFIGS.parent == Path(sb3_gaits.__file__).parent


@pytest.mark.slow
def test_the_wheel_holds_the_zoo_configs(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
        + ["-w", str(tmp_path), str(REPO)],
        check=True,
        timeout=300,
    )
    (wheel,) = tmp_path.glob("sb3_gaits-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for config in sorted(ZOO_CONFIGS.glob("*.yml")):
        assert f"sb3_gaits/zoo_configs/{config.name}" in names
