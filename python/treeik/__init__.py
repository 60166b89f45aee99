"""treeik: inverse kinematics for planar limbs shaped as binary trees.

The heavy lifting happens in the Rust core (``treeik._core``); this package
re-exports it with a typed API and adds the command line, rendering and the
browser workbench.
"""

from treeik._core import (
    CROSSOVERS,
    MUTATIONS,
    OBJECTIVES,
    PRESETS,
    SELECTIONS,
    STATISTICS_FIELDS,
    TRACK_PLANNERS,
    TRACK_STRATEGIES,
    ConfigError,
    DocumentError,
    Edge,
    Evaluation,
    Individual,
    Motion,
    Population,
    PoseError,
    Scenario,
    ScenarioError,
    Statistics,
    Tracker,
    TrackFrame,
    TreeikError,
    __version__,
    track_parameters,
)
from treeik.bundled import bundled_motion_path, bundled_motions, bundled_path, bundled_scenarios, load_motion, load_scenario
from treeik.engine import Engine
from treeik.objective import Objective

__all__ = [
    "CROSSOVERS",
    "MUTATIONS",
    "OBJECTIVES",
    "PRESETS",
    "SELECTIONS",
    "STATISTICS_FIELDS",
    "Engine",
    "Individual",
    "Motion",
    "Objective",
    "Population",
    "Statistics",
    "ConfigError",
    "DocumentError",
    "Edge",
    "Evaluation",
    "PoseError",
    "Scenario",
    "ScenarioError",
    "TRACK_PLANNERS",
    "TRACK_STRATEGIES",
    "TrackFrame",
    "Tracker",
    "TreeikError",
    "__version__",
    "bundled_motion_path",
    "bundled_motions",
    "bundled_path",
    "bundled_scenarios",
    "load_motion",
    "load_scenario",
    "track_parameters",
]
