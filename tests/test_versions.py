"""The dependency ranges are the tested versions; the CPU is recorded beside them."""
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from test_front_door import _pins  # constraints.txt as {name: version}

from terrainrun.versions import NUMERICAL_PACKAGES, cpu_description

ROOT = Path(__file__).resolve().parents[1]


def _requirements() -> dict:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"]) + [r for extra in project["optional-dependencies"].values() for r in extra]
    return {Requirement(r).name.lower().replace("_", "-"): Requirement(r) for r in reqs if "terrainrun" not in r}


def test_every_range_admits_the_tested_version():
    pins = _pins()
    for name, req in _requirements().items():
        assert name in pins, f"pyproject requires {name}, constraints.txt does not pin it"
        assert req.specifier.contains(pins[name]), f"{req} does not admit the tested {name}=={pins[name]}"


def test_numerical_packages_are_held_at_the_tested_minor_version():
    pins, reqs = _pins(), _requirements()
    for name in NUMERICAL_PACKAGES:
        if name not in reqs:
            continue
        major, minor, *_ = pins[name].split(".")
        nxt = f"{major}.{int(minor) + 1}.0"
        assert not reqs[name].specifier.contains(nxt), f"{reqs[name]} admits {name} {nxt}, which was never tested"


def test_cpu_description_names_the_model_and_the_simd_sets():
    info = "processor\t: 0\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse4_2 avx fma avx2\n\nprocessor\t: 1\n"
    assert cpu_description(info) == "AMD EPYC (avx2 fma avx sse4_2)"
    assert cpu_description("model name : X\nflags : avx512f avx2\n") == "X (avx512f avx2)"
    assert "no SIMD flags" in cpu_description("model name : Y\n")
