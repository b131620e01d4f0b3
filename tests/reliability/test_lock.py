"""The lock (requirements/lock.txt) agrees with pyproject.toml, and the venv is exactly the lock.

- every requirement of pyproject.toml (core and every extra) and of requirements/bootstrap.in is
  pinned in the lock, at a version its range admits;
- every pin that the lock says comes from pyproject.toml is still asked for there (no stale pin);
- every distribution installed beside i2sl is pinned in the lock at its installed version, and
  every pin is installed (the venv of `make test` is built from the lock with --no-deps).
"""

from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

REPO = Path(__file__).resolve().parents[2]
LOCK = REPO / "requirements" / "lock.txt"
BOOTSTRAP = REPO / "requirements" / "bootstrap.in"


def parse_lock(text: str) -> tuple[dict[str, Version], dict[str, set[str]]]:
    """``(pins, via)``: name -> pinned version, name -> what the lock says asked for it."""
    pins: dict[str, Version] = {}
    via: dict[str, set[str]] = {}
    current = None
    for line in text.splitlines():
        m = re.match(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)", line)
        if m:
            current = canonicalize_name(m.group(1))
            if current in pins:
                raise ValueError(f"{current}: pinned twice in the lock")
            pins[current] = Version(m.group(2))
            via[current] = set()
            continue
        m = re.match(r"^\s+#\s+(?:via\s+)?(\S.*)$", line)
        if current and m and m.group(1) != "via":
            via[current].add(m.group(1).strip())
        elif line and not line.startswith((" ", "#")):
            raise ValueError(f"{line!r}: not an exact pin (name==version)")
    return pins, via


def project_requirements(pyproject: dict) -> list[Requirement]:
    """The core dependencies and every optional set of a parsed pyproject.toml."""
    project = pyproject["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    for extra in project.get("optional-dependencies", {}).values():
        reqs += [Requirement(r) for r in extra]
    return reqs


def disagreements(pyproject: dict, bootstrap: list[str], lock_text: str) -> list[str]:
    """Every way in which the lock does not match what pyproject.toml and bootstrap.in ask for."""
    pins, via = parse_lock(lock_text)
    problems = []
    wanted = project_requirements(pyproject) + [Requirement(r) for r in bootstrap]
    for req in wanted:
        if req.marker is not None and not req.marker.evaluate():
            continue
        name = canonicalize_name(req.name)
        if name not in pins:
            problems.append(f"{req}: not in the lock")
        elif not req.specifier.contains(pins[name], prereleases=True):
            problems.append(f"{req}: the lock pins {pins[name]}")
    asked = {canonicalize_name(r.name) for r in wanted}
    for name, sources in via.items():
        from_project = any(s.startswith(f"{pyproject['project']['name']} (pyproject.toml)") for s in sources)
        if from_project and name not in asked:
            problems.append(f"{name}: pinned for pyproject.toml, which no longer asks for it")
    return problems


def _bootstrap() -> list[str]:
    return [ln.strip() for ln in BOOTSTRAP.read_text().splitlines() if ln.strip() and not ln.startswith("#")]


def test_the_lock_agrees_with_pyproject() -> None:
    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert disagreements(pyproject, _bootstrap(), LOCK.read_text()) == []


def test_the_check_catches_each_kind_of_disagreement() -> None:
    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text())
    lock = LOCK.read_text()
    pins, _ = parse_lock(lock)
    numpy = f"numpy=={pins['numpy']}"
    # a range that the pin no longer meets
    moved = {**pyproject, "project": {**pyproject["project"], "dependencies": [
        *pyproject["project"]["dependencies"], f"numpy>{pins['numpy']}"]}}
    assert any("numpy>" in p and "the lock pins" in p for p in disagreements(moved, _bootstrap(), lock))
    # a new dependency that nobody locked
    added = {**pyproject, "project": {**pyproject["project"], "dependencies": [
        *pyproject["project"]["dependencies"], "not-a-locked-package>=1"]}}
    assert disagreements(added, _bootstrap(), lock) == ["not-a-locked-package>=1: not in the lock"]
    # a dependency dropped from pyproject.toml while its pin stays
    dropped = {**pyproject, "project": {**pyproject["project"], "dependencies": [
        d for d in pyproject["project"]["dependencies"] if not d.startswith("joblib")]}}
    assert any(p.startswith("joblib: pinned for pyproject.toml") for p in disagreements(dropped, _bootstrap(), lock))
    # a line that is not an exact pin
    with pytest.raises(ValueError, match="not an exact pin"):
        parse_lock(lock.replace(numpy, "numpy>=2"))


def test_the_venv_is_exactly_the_lock() -> None:
    pins, _ = parse_lock(LOCK.read_text())
    installed = {canonicalize_name(d.metadata["Name"]): Version(d.version) for d in metadata.distributions()}
    installed.pop("i2sl", None)  # the project itself, installed editable from this tree
    unpinned = {n: str(v) for n, v in installed.items() if n not in pins}
    assert unpinned == {}, "installed but not in the lock (run `make lock`, or rebuild the venv: `make venv`)"
    differ = {n: (str(installed[n]), str(v)) for n, v in pins.items() if n in installed and installed[n] != v}
    assert differ == {}, "installed (left) differs from the lock (right): rebuild the venv (`make venv`)"
    missing = sorted(n for n in pins if n not in installed)
    assert missing == [], "pinned but not installed: rebuild the venv (`make venv`)"
