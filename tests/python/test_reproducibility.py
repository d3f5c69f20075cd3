"""Host facts in results, and the portable-math switch (snake.reproducibility)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import yaml

from snake.reproducibility import PORTABLE_MATH_ENV, host_facts, portable_math_env

#: 5 s of AF-local in a maze with a constant tonic input: a digest of every body position.
_TRAJECTORY = """
import hashlib, numpy as np
from snake.envs.contact_maze import ContactMazeEnv
env = ContactMazeEnv(feedback_owner="local")
env.reset(seed=7)
a = {"tonic": np.full(4, 0.3, np.float32), "option": 2, "termination": np.zeros(1, np.float32)}
h = hashlib.sha256()
for _ in range(150):
    env.step(a)
    h.update(env.sim.robot.state.pos.tobytes())
print(h.hexdigest())
"""


def _digest(env: dict) -> str:
    out = subprocess.run([sys.executable, "-c", _TRAJECTORY], env=env, capture_output=True,
                         text=True, timeout=300, check=True)
    return out.stdout.strip().splitlines()[-1]


def _without_fma(env: dict) -> dict:
    """``env`` as on a host whose libm has no FMA, AVX2 or AVX-512 (glibc's tunables)."""
    return {**env, "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F"}


def test_host_facts_name_what_changes_the_last_bits():
    facts = host_facts()
    assert set(facts) == {"cpu", "cpu_flags", "machine", "libc", "python", "packages",
                          "portable_math"}
    assert set(facts["cpu_flags"]) <= {"fma", "avx", "avx2", "avx512f"}
    assert facts["packages"]["numpy"] and facts["packages"]["pybullet"]
    assert facts["libc"].startswith("glibc") or sys.platform != "linux"
    assert facts["portable_math"] is False


@pytest.mark.skipif("fma" not in host_facts()["cpu_flags"], reason="needs a CPU with FMA")
def test_portable_math_gives_one_trajectory_whatever_the_cpu_offers():
    """Without the switch, hiding FMA from libm changes the trajectory's bits (what another
    host does); with it, the same run is bit-identical however much more is hidden."""
    base = dict(os.environ)
    assert _digest(base) != _digest(_without_fma(base))
    portable = portable_math_env(base)
    narrower = {**portable, "GLIBC_TUNABLES": PORTABLE_MATH_ENV["GLIBC_TUNABLES"]
                + ",-SSE4_1,-SSE4_2", "OPENBLAS_CORETYPE": "Prescott"}
    assert _digest(portable) == _digest(narrower) == _digest(portable)


def test_cli_restarts_under_portable_math(tmp_path):
    out = tmp_path / "scan"
    subprocess.run([sys.executable, "-m", "snake.cli", "--portable-math", "experiment",
                    "stability", "--quick", "--tasks", "maze", "--methods", "c1",
                    "--physics", "nominal", "--seconds", "0.5", "--out", str(out)],
                   check=True, capture_output=True, timeout=300)
    host = yaml.safe_load((out / "config.yml").read_text())["host"]
    assert host["portable_math"] is True


def test_a_results_config_loads_again_as_config(tmp_path):
    """config.yml with its host facts is still a valid --config file."""
    from snake.cli import main

    out = tmp_path / "scan"
    assert main(["experiment", "stability", "--quick", "--tasks", "maze", "--methods", "c1",
                 "--physics", "nominal", "--seconds", "0.5", "--out", str(out)]) == 0
    assert main(["experiment", "stability", "--config", str(out / "config.yml"),
                 "--print-config"]) == 0
