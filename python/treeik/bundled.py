"""The scenarios shipped inside the package, found by name."""

from __future__ import annotations

from pathlib import Path

from treeik._core import Motion, Scenario, ScenarioError

_DIR = Path(__file__).with_name("scenarios")

#: The scenario used when none is named.
DEFAULT_SCENARIO = "report-example"


def bundled_scenarios() -> list[str]:
    """Names of the bundled scenarios (file names without ``.txt``), sorted."""
    return sorted(p.stem for p in _DIR.glob("*.txt"))


def bundled_path(name: str) -> Path:
    """Path of the bundled scenario ``name``; raises ``ScenarioError`` listing the valid names."""
    path = _DIR / f"{name}.txt"
    if name not in bundled_scenarios():
        names = ", ".join(bundled_scenarios())
        raise ScenarioError(f"no bundled scenario named {name!r}; choose one of: {names}")
    return path


def load_bundled(name: str) -> Scenario:
    """The bundled scenario ``name``, named by that name (not by its path inside the installed package)."""
    return Scenario.parse(bundled_path(name).read_bytes(), name=name)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario from a file path, or a bundled scenario by name."""
    p = Path(name_or_path)
    if p.exists() or p.suffix or "/" in str(name_or_path):
        return Scenario.load(p)
    return load_bundled(str(name_or_path))


_MOTIONS = Path(__file__).with_name("motions")


def bundled_motions() -> list[str]:
    """Names of the bundled motions (file names without ``.txt``), sorted."""
    return sorted(p.stem for p in _MOTIONS.glob("*.txt"))


def bundled_motion_path(name: str) -> Path:
    """Path of the bundled motion ``name``; raises ``ScenarioError`` listing the valid names."""
    if name not in bundled_motions():
        names = ", ".join(bundled_motions())
        raise ScenarioError(f"no bundled motion named {name!r}; choose one of: {names}")
    return _MOTIONS / f"{name}.txt"


def load_motion(name_or_path: str | Path) -> Motion:
    """Load a motion from a file path, or a bundled motion by name (``Motion.load`` does the same)."""
    return Motion.load(name_or_path)
