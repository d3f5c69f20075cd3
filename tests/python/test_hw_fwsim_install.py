"""The firmware simulator builds from the sources installed with the package.

An installed package has no repository: ``snake.hw.fwsim`` builds from the copy of
``firmware/`` that CMake installs as package data (``snake/_firmware``). This test lays
out exactly what the install rule of CMakeLists.txt copies, builds it standalone and
runs the result.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from pathlib import Path

import pytest

from snake.hw import fwsim
from snake.hw.link import open_link

ROOT = Path(__file__).resolve().parents[2]


def _installed_copy(dest: Path) -> Path:
    text = (ROOT / "CMakeLists.txt").read_text()
    dirs = re.search(r"install\(DIRECTORY (.*?)\n\s+DESTINATION snake/_firmware", text, re.S)
    assert dirs, "CMakeLists.txt installs the firmware sources as package data"
    fw = dest / "_firmware"
    for d in dirs.group(1).split():
        src = ROOT / d
        shutil.copytree(src, fw / src.name,
                        ignore=lambda _d, names: [n for n in names
                                                  if Path(_d, n).is_file()
                                                  and not n.endswith((".c", ".h", ".txt"))])
    shutil.copy(ROOT / "firmware" / "CMakeLists.txt", fw / "CMakeLists.txt")
    return fw


@pytest.mark.slow
def test_the_simulator_builds_and_runs_from_the_installed_sources(tmp_path: Path):
    src = _installed_copy(tmp_path)
    assert not (src.parent / "tools").exists() and not (src.parent / "tests").exists()
    build = fwsim.build_firmware(tmp_path / "build", source_dir=src, timeout_s=600)
    with fwsim.UdpFirmwareSim(build, max_seconds=10) as sim:
        link = open_link(sim.url, insecure=True)
        for _ in range(5):
            link.step([200, 0, 0, 0], timeout=0.1)
        assert link.state.applied_duty[0] == 200
        link.close()


def test_the_default_build_dir_is_the_checkout_or_the_user_cache(monkeypatch, tmp_path: Path):
    monkeypatch.setattr(fwsim, "REPO_ROOT", ROOT)  # a checkout (editable or not installed)
    assert fwsim.default_build_dir() == ROOT / "build" / "fwsim"
    monkeypatch.setattr(fwsim, "REPO_ROOT", tmp_path)  # as if installed
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    import snake

    assert fwsim.default_build_dir() == tmp_path / "cache" / "snake" / f"fwsim-{snake.__version__}"


def test_a_simulator_built_before_sessions_is_refused_not_waited_for(tmp_path: Path):
    # stands in for an snk_fw_sim built from older sources: "port N", then nothing
    exe = tmp_path / "snk_fw_sim"
    exe.write_text("#!/bin/sh\necho 'port 9'\nexec sleep 30\n")
    exe.chmod(0o755)
    (tmp_path / "libsnake_fwsim.so").write_bytes(b"")
    t0 = time.monotonic()
    with pytest.raises(ChildProcessError, match="no session epoch"):
        fwsim.UdpFirmwareSim(tmp_path, max_seconds=30)
    assert time.monotonic() - t0 < 10.0


def test_the_own_build_is_stale_once_a_firmware_source_is_newer(tmp_path: Path):
    src, build = tmp_path / "src", tmp_path / "build"
    (src / "common").mkdir(parents=True)
    build.mkdir()
    (build / "snk_fw_sim").write_bytes(b"")
    (src / "common" / "a.c").write_text("")
    os.utime(src / "common" / "a.c", (1e9, 1e9))
    os.utime(build / "snk_fw_sim", (2e9, 2e9))
    assert not fwsim._older_than_sources(build, src)
    os.utime(src / "common" / "a.c", (3e9, 3e9))
    assert fwsim._older_than_sources(build, src)
