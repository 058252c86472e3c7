"""The supported range of every dependency is stated once, in pyproject.toml, and the three pin sets agree
with it: ``.ci/lower-bounds.txt`` pins exactly each lower bound (``.ci/lower_bounds lower`` tests them),
``.ci/colab-versions.txt`` (a hosted runtime's versions) and ``environment.txt`` (what CI runs) lie inside
the range."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parent.parent


def requirements() -> dict[str, Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    for extra in project.get("optional-dependencies", {}).values():
        reqs += [Requirement(r) for r in extra]
    return {canonicalize_name(r.name): r for r in reqs}


def pins(path: Path) -> dict[str, Version]:
    """``name==version`` lines of a requirements or constraints file (comments, options, -e lines skipped)."""
    found = {}
    for line in path.read_text().splitlines():
        match = re.match(r"^([A-Za-z0-9_.\-]+)(\[[^\]]*\])?==([^\s;#]+)", line.strip())
        if match:
            found[canonicalize_name(match.group(1))] = Version(match.group(3))
    return found


def lower_bound(req: Requirement) -> Version:
    bounds = [Version(s.version) for s in req.specifier if s.operator == ">="]
    assert len(bounds) == 1, f"{req}: state exactly one lower bound (>=) in pyproject.toml"
    return bounds[0]


def test_lower_bound_pins_are_exactly_the_lower_bounds_of_pyproject():
    lower = pins(ROOT / ".ci" / "lower-bounds.txt")
    for name, req in requirements().items():
        if name == "dask":  # the optional extra for clusters: the lower-bound job does not install it
            continue
        assert name in lower, f"{name} has no pin in .ci/lower-bounds.txt (its bound {req.specifier} is untested)"
        assert lower[name] == lower_bound(req), (f"{name}: .ci/lower-bounds.txt pins {lower[name]}, "
                                                 f"pyproject.toml's lower bound is {lower_bound(req)}")


@pytest.mark.parametrize("pin_file", ["environment.txt", ".ci/colab-versions.txt", ".ci/lower-bounds.txt"])
def test_every_pin_set_lies_inside_the_supported_range(pin_file):
    pinned = pins(ROOT / pin_file)
    reqs = requirements()
    checked = [name for name in pinned if name in reqs]
    assert len(checked) >= 10, f"{pin_file}: expected the core dependencies pinned, found {checked}"
    for name in checked:
        assert reqs[name].specifier.contains(pinned[name], prereleases=True), (
            f"{pin_file} pins {name}=={pinned[name]}, outside pyproject.toml's {reqs[name].specifier}")


def test_colab_versions_are_the_series_the_hosted_runtime_ships():
    # Colab (2026): numpy 2.1.x, numba 0.61.x, matplotlib 3.9+; the lowest release of each series is tested.
    colab = pins(ROOT / ".ci" / "colab-versions.txt")
    assert colab["numpy"].release[:2] == (2, 1)
    assert colab["numba"].release[:2] == (0, 61)
    assert colab["matplotlib"] >= Version("3.9")


def test_a_pin_outside_the_range_is_caught(tmp_path):
    bad = tmp_path / "pins.txt"
    bad.write_text("numpy==1.25.2\n")
    req = requirements()["numpy"]
    assert not req.specifier.contains(pins(bad)["numpy"])
