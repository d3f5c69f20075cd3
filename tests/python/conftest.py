"""Shared fixtures of the Python test suite."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def fw_build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Directory with the host build of the firmware (``snk_fw_sim``, ``libsnake_fwsim.so``).

    Reuses ``$SNAKE_FW_BUILD_DIR`` or the ctest build tree of ``tools/test.sh``, else
    builds the firmware into a temporary directory.
    """
    from snake.hw import fwsim

    for d in (
        os.environ.get("SNAKE_FW_BUILD_DIR"),
        ROOT / "build" / "ctest" / "firmware",
        ROOT / "build" / "hw-ctest" / "firmware",
    ):
        if d and (Path(d) / "snk_fw_sim").is_file() and (Path(d) / "libsnake_fwsim.so").is_file():
            return Path(d)
    return fwsim.build_firmware(tmp_path_factory.mktemp("fw"), source_dir=ROOT / "firmware")
