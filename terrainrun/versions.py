"""Versions of the packages that set the numbers (recorded by training and the report)."""
from __future__ import annotations

import platform
import sys
from importlib import metadata

# every package whose version can change a simulated or learned number
NUMERICAL_PACKAGES = ("mujoco", "numpy", "numba", "llvmlite", "scipy", "torch", "stable-baselines3",
                      "gymnasium", "cloudpickle")


# the instruction sets whose presence changes which SIMD code numpy, numba, OpenBLAS and torch run
SIMD_FLAGS = ("avx512f", "avx2", "fma", "avx", "sse4_2", "neon", "asimd")


def cpu_description(cpuinfo: str | None = None) -> str:
    """The CPU's model name and the widest SIMD sets it has, e.g. ``"AMD EPYC (avx2 fma avx sse4_2)"``.

    A simulated number can differ in its last bits between CPUs (different SIMD paths in numpy,
    numba, OpenBLAS and torch), and a long rollout amplifies that: the report records this beside
    the package versions. Read from /proc/cpuinfo where it exists, else ``platform.processor()``.
    """
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo") as f:
                cpuinfo = f.read()
        except OSError:
            return platform.processor() or "unknown"
    fields = {}
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        fields.setdefault(key.strip().lower(), value.strip())
    name = fields.get("model name") or fields.get("hardware") or platform.processor() or "unknown"
    flags = set((fields.get("flags") or fields.get("features") or "").split())
    return f"{name} ({' '.join(f for f in SIMD_FLAGS if f in flags) or 'no SIMD flags listed'})"


def package_versions(packages=NUMERICAL_PACKAGES) -> dict:
    """``{"python": ..., "cpu": ..., "terrainrun": ..., "mujoco": ..., ...}``; None for a package not installed."""
    out = {"python": sys.version.split()[0], "platform": platform.platform(), "machine": platform.machine(),
           "cpu": cpu_description()}
    for name in ("terrainrun", *packages):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out
