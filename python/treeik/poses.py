"""The one check of poses that come from outside the core (a Python strategy's output, an
optimiser's): the shape, the type, finite angles within range (within ±1e6 degrees,
``MAX_ANGLE``, or the joint's limits if they reach farther; a limited joint's within its
limits). A pose that fails is refused with a ``PoseError`` naming the field (``what[i][j]``,
the edge's path) and what was expected, before it reaches an evaluation, a score or a drawing."""

from __future__ import annotations

from typing import Any

import numpy as np

from treeik._core import MAX_ANGLE, PoseError, Scenario

__all__ = ["MAX_ANGLE", "angle_bounds", "check_poses"]


def angle_bounds(scenario: Scenario) -> np.ndarray:
    """Per edge, the largest magnitude an angle may have in a pose: ``MAX_ANGLE`` (the core's), or
    the joint's limits if they reach farther (as the core's own check)."""
    return np.array([max(MAX_ANGLE, abs(e.min), abs(e.max)) for e in scenario.edges])


def check_poses(scenario: Scenario, angles: Any, what: str = "poses") -> np.ndarray:
    """``angles`` as a C-contiguous ``(n, edges)`` float64 array of poses of ``scenario``, checked;
    a single pose (1-D) is read as one row. ``what`` names the value in the message."""
    from treeik._files import cut

    dof = scenario.dof
    try:
        a = np.asarray(angles)
    except (ValueError, TypeError) as e:
        raise PoseError(f"{what}: must be an array (n, {dof}) of joint angles in degrees ({cut(str(e))})") from None
    if a.dtype == object or a.dtype.kind not in "fiu":
        raise PoseError(f"{what}: must hold numbers (an array of float64, shape (n, {dof})), got dtype {cut(str(a.dtype))}")
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != dof:
        shape = "x".join(map(str, np.shape(angles))) or "a scalar"
        raise PoseError(f"{what}: must have shape (n, {dof}), one angle per edge, got {cut(shape)}")
    a = np.ascontiguousarray(a, dtype=np.float64)
    edges = scenario.edges
    free = np.array([e.free for e in edges], dtype=bool)
    bound = angle_bounds(scenario)
    low = np.where(free, -bound, [e.min for e in edges])
    high = np.where(free, bound, [e.max for e in edges])
    with np.errstate(invalid="ignore"):
        bad = ~((a >= low - 1e-9) & (a <= high + 1e-9))
    if bad.any():
        i, j = (int(k) for k in np.argwhere(bad)[0])
        v = float(a[i, j])
        e = edges[j]
        if not np.isfinite(v):
            why = "is not a finite number"
        elif e.free:
            why = f"{v:.6g} is outside [-{bound[j]:g}, {bound[j]:g}] degrees"
        else:
            why = f"{v:.6g} is outside the joint's limits [{e.min:g}, {e.max:g}]"
        raise PoseError(f"{what}[{i}][{j}] (edge {cut(e.path)}): {why}")
    return a
