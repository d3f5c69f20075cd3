"""What changes a simulation's last bits from host to host, and the switch that pins it.

A trajectory is deterministic for a seed on one host. Across hosts it is not: glibc's libm
and numpy pick their maths kernels at run time from the CPU's features (FMA, AVX2,
AVX-512), and a one-ulp difference in one step grows over a contact-rich run
(docs/sim.md, "Reproducibility"). :func:`host_facts` lists what decides it, for every
result's ``config.yml``; :data:`PORTABLE_MATH_ENV` is the environment that makes those
libraries use their x86-64-v2 baseline kernels on every host (``snake --portable-math``).
Standard library only.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform

__all__ = ["PORTABLE_MATH_ENV", "PORTABLE_MATH_FLAG", "host_facts", "portable_math_active",
           "portable_math_env"]

#: The environment variable that says the portable-math environment is in force.
PORTABLE_MATH_FLAG = "SNAKE_PORTABLE_MATH"
#: Run-time dispatch pinned to the x86-64-v2 baseline: glibc's libm variants (no FMA, AVX,
#: AVX2, AVX-512 code paths), numpy's SIMD kernels (its baseline is X86_V2), PyTorch's
#: kernels and one thread (no reduction order that depends on the thread count).
PORTABLE_MATH_ENV = {
    "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX,-AVX2,-FMA,-FMA4,-AVX512F",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
    "ATEN_CPU_CAPABILITY": "default",
    "OMP_NUM_THREADS": "1",
    PORTABLE_MATH_FLAG: "1",
}
#: CPU flags that change which kernels those libraries run.
_CPU_FLAGS = ("fma", "avx", "avx2", "avx512f")
#: Packages whose version changes the numbers.
_PACKAGES = ("soft-snake-cpg", "pybullet", "numpy", "torch", "stable-baselines3")


def portable_math_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """``base`` (default ``os.environ``) with :data:`PORTABLE_MATH_ENV` set."""
    env = dict(os.environ if base is None else base)
    env.update(PORTABLE_MATH_ENV)
    return env


def portable_math_active() -> bool:
    """Whether this process runs under :data:`PORTABLE_MATH_ENV`."""
    return all(os.environ.get(k) == v for k, v in PORTABLE_MATH_ENV.items())


def _cpu() -> tuple[str, list[str]]:
    """CPU model name and which of :data:`_CPU_FLAGS` it has (Linux ``/proc/cpuinfo``)."""
    model, flags = platform.processor() or platform.machine(), set()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key.strip() == "model name":
                    model = value.strip()
                elif key.strip() == "flags":
                    flags = set(value.split())
                    break
    except OSError:
        pass
    return model, [f for f in _CPU_FLAGS if f in flags]


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def host_facts() -> dict:
    """The facts of this host that decide a simulation's last bits.

    Returns
    -------
    dict
        ``cpu`` (model name), ``cpu_flags`` (which of FMA, AVX, AVX2, AVX-512F it has),
        ``machine``, ``libc`` (name and version), ``python``, ``packages`` (versions of
        this project, PyBullet, numpy, torch, SB3), ``portable_math`` (whether
        ``snake --portable-math`` is in force).
    """
    model, flags = _cpu()
    libc, libc_version = platform.libc_ver()
    return {"cpu": model, "cpu_flags": flags, "machine": platform.machine(),
            "libc": f"{libc} {libc_version}".strip(), "python": platform.python_version(),
            "packages": {p: _version(p) for p in _PACKAGES},
            "portable_math": portable_math_active()}
