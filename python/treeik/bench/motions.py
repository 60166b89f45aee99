"""Motions with an exact, continuous answer, and the re-checks a tracked run is held to.

A limb from ``treeik.generate`` keeps a reference pose that moves smoothly in joint
space: joint ``j`` follows ``a0 + A·sin(2π·f·t/D + φ)`` (``f`` whole cycles per
duration ``D``, so the motion loops), with ``A`` chosen so that no joint turns by
more than a set step per frame and limited joints stay inside their limits. Every
leaf's position at every frame time becomes a ``keys linear`` keyframe, so at frame
times the targets are exactly the reference pose's leaves. Obstacles keep a
clearance from the reference pose at every frame and stay clear of it at every
sub-step in between (checked with the core's own evaluation); one class has an
obstacle that moves. The re-check functions (``recheck``, ``joint_steps``,
``swept_crossings``) judge any sequence of tracked rows the same way.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from treeik._core import Motion, Scenario, forward_kinematics, segment_distances
from treeik.generate import GeneratorError, _obstacles, generate

#: Frames per second of the generated motions (the tracker's default).
FPS = 30.0
#: Sub-steps per frame of the straight joint-space move that the swept check evaluates.
SUBSTEPS = 8
#: A frame is exact when its answer is feasible and every leaf is within this of its target.
EXACT = 1e-6
#: A step larger than this (degrees, any joint) is a jump.
JUMP_DEGREES = 20.0
#: Rounds of dropping obstacles a sub-step meets and placing new ones before giving up.
MAX_ROUNDS = 20
#: Candidate positions tried for the moving obstacle.
MOVING_CANDIDATES = 3000


@dataclass(frozen=True)
class MotionClass:
    """A kind of generated motion: ``generate``'s limb, the obstacles and the reference motion's pace."""

    name: str
    mode: str  # generate's mode: "depth", "leaves" or "chain"
    size: int
    obstacles: int
    frames: int
    max_step: float = 0.3  # degrees per frame, any joint
    limits: float | None = None
    moving: bool = False  # one more obstacle, moving near the limb


#: The generated classes of the benchmark, by name.
CLASSES: dict[str, MotionClass] = {
    c.name: c
    for c in [
        *(MotionClass(f"depth{d}", "depth", d, 5 * d, 240 if d <= 6 else 180 if d == 7 else 120) for d in range(3, 9)),
        MotionClass("chain30", "chain", 30, 15, 240, max_step=0.1),
        MotionClass("chain100", "chain", 100, 25, 180, max_step=0.03),
        MotionClass("limits", "leaves", 12, 20, 240, limits=45.0),
        MotionClass("moving", "chain", 30, 15, 240, max_step=0.1, moving=True),
    ]
}


@dataclass(frozen=True)
class Instance:
    """A generated motion: its scenario, its motion and the reference pose at every frame."""

    name: str
    scenario: Scenario
    scenario_text: str
    motion: Motion
    motion_text: str
    reference: np.ndarray  # (frames, edges): joint angles at time k / fps
    fps: float
    seed: int
    reference_step: float  # the reference motion's largest joint step per frame, degrees

    @property
    def frames(self) -> int:
        """Frames in one loop of the motion."""
        return len(self.reference)

    def times(self) -> np.ndarray:
        """The frame times, seconds."""
        return np.arange(self.frames) / self.fps

    def save(self, directory: str | Path) -> list[Path]:
        """Write NAME.txt (scenario), NAME.motion.txt and NAME.reference.json into ``directory``."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        ref = {
            "fps": self.fps,
            "seed": self.seed,
            "reference_step": self.reference_step,
            "times": self.times().tolist(),
            "angles": self.reference.tolist(),
        }
        files = [
            (d / f"{self.name}.txt", self.scenario_text),
            (d / f"{self.name}.motion.txt", self.motion_text),
            (d / f"{self.name}.reference.json", json.dumps(ref) + "\n"),
        ]
        for path, text in files:
            path.write_text(text, encoding="utf-8")
        return [p for p, _ in files]


# ---------------------------------------------------------------- re-checks


def free_joints(scenario: Scenario) -> np.ndarray:
    """Which joints are free (their angles wrap modulo 360)."""
    return np.array([e.free for e in scenario.edges], dtype=bool)


def joint_deltas(scenario: Scenario, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``b - a`` joint by joint, free joints the shortest way round (in ``[-180, 180)``)."""
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    free = free_joints(scenario)
    d[..., free] = (d[..., free] + 180.0) % 360.0 - 180.0
    return d


def joint_steps(scenario: Scenario, angles: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """The largest joint change (degrees, free joints on the circle) from each pose to the next."""
    a = np.asarray(angles, dtype=float)
    if len(a) < 2:
        return np.zeros(0)
    return np.abs(joint_deltas(scenario, a[:-1], a[1:])).max(axis=1)


def _moves_geometry(motion: Motion | None) -> bool:
    return motion is not None and any(not p.startswith("target") for p in motion.parts)


def swept_crossings(
    scenario: Scenario,
    motion: Motion | None,
    angles: Sequence[Sequence[float]] | np.ndarray,
    times: Sequence[float] | np.ndarray,
    *,
    substeps: int = SUBSTEPS,
    walls: bool = True,
) -> np.ndarray:
    """For each move from one pose to the next: whether the straight joint-space move meets an obstacle.

    The move is evaluated at ``substeps - 1`` poses strictly between the two (at
    fractions ``s / substeps``; free joints the shortest way round), each in the
    scenario as ``motion`` places it at the interpolated time (moving obstacles and
    start point included). A move with violations at any of them is a swept crossing.
    """
    a = np.asarray(angles, dtype=float)
    t = np.asarray(times, dtype=float)
    n = len(a)
    if n < 2 or substeps < 2:
        return np.zeros(max(n - 1, 0), dtype=bool)
    u = np.arange(1, substeps) / substeps
    d = joint_deltas(scenario, a[:-1], a[1:])
    poses = a[:-1, None, :] + u[None, :, None] * d[:, None, :]  # (moves, substeps - 1, edges)
    if not _moves_geometry(motion):
        _, viol = scenario.evaluate_many(poses.reshape(-1, a.shape[1]), walls=walls)
        return np.asarray(viol).reshape(n - 1, substeps - 1).max(axis=1) > 0
    assert motion is not None
    hit = np.zeros(n - 1, dtype=bool)
    for i in range(n - 1):
        for s, us in enumerate(u):
            at = motion.scenario_at(scenario, float(t[i] + us * (t[i + 1] - t[i])))
            if at.evaluate(poses[i, s], walls=walls).violations > 0:
                hit[i] = True
                break
    return hit


@dataclass(frozen=True)
class Recheck:
    """A tracked run judged against the scenario at each frame's time."""

    max_distance: np.ndarray  # (frames,) largest leaf distance, re-evaluated
    violations: np.ndarray  # (frames,) violations, re-evaluated
    exact: np.ndarray  # (frames,) feasible and within EXACT
    steps: np.ndarray  # (frames - 1,) largest joint change, degrees
    swept: np.ndarray  # (frames - 1,) the move from the previous frame meets an obstacle
    mismatches: int  # rows whose own feasible / max_distance disagree with the re-check

    @property
    def jumps(self) -> int:
        """Moves in which some joint turns by more than JUMP_DEGREES."""
        return int((self.steps > JUMP_DEGREES).sum())


def recheck(
    scenario: Scenario,
    motion: Motion | None,
    rows: Sequence[dict[str, Any]],
    *,
    substeps: int = SUBSTEPS,
    walls: bool = True,
) -> Recheck:
    """Re-check tracked rows (``time`` and ``angles`` each; ``feasible`` and ``max_distance`` compared if given).

    Every row's angles are evaluated in ``motion.scenario_at(scenario, time)``
    (``scenario`` itself without a motion); steps and swept crossings are taken
    between consecutive rows. The rows' own ``step`` or ``swept`` fields are not used.
    """
    angles = np.array([r["angles"] for r in rows], dtype=float)
    times = np.array([r["time"] for r in rows], dtype=float)
    dist = np.zeros(len(rows))
    viol = np.zeros(len(rows), dtype=int)
    mismatches = 0
    for k, r in enumerate(rows):
        at = scenario if motion is None else motion.scenario_at(scenario, float(times[k]))
        e = at.evaluate(angles[k], walls=walls)
        dist[k], viol[k] = e.max_distance, e.violations
        if "feasible" in r and bool(r["feasible"]) != (e.violations == 0):
            mismatches += 1
        elif "max_distance" in r and abs(float(r["max_distance"]) - e.max_distance) > 1e-9 * max(1.0, e.max_distance):
            mismatches += 1
    return Recheck(
        max_distance=dist,
        violations=viol,
        exact=(viol == 0) & (dist <= EXACT),
        steps=joint_steps(scenario, angles),
        swept=swept_crossings(scenario, motion, angles, times, substeps=substeps, walls=walls),
        mismatches=mismatches,
    )


# ---------------------------------------------------------------- the generator


def _reference_angles(
    a0: np.ndarray, mins: np.ndarray, maxs: np.ndarray, free: np.ndarray, frames: int, max_step: float, rng: np.random.Generator
) -> np.ndarray:
    """Joint angles at frames ``0..frames`` (the last is the loop's end, equal to the first)."""
    e = len(a0)
    cycles = rng.integers(1, 3, e)  # 1 or 2 whole cycles per loop
    phases = rng.uniform(0.0, 2 * math.pi, e)
    share = rng.uniform(0.5, 1.0, e)
    # |sin(x + h) - sin(x)| <= 2 sin(h / 2): the amplitude that keeps a joint's step within its share of max_step.
    amp = share * max_step / (2 * np.sin(math.pi * cycles / frames))
    room = np.minimum(a0 - mins, maxs - a0)
    amp = np.where(free, amp, np.minimum(amp, 0.95 * room))
    k = np.arange(frames + 1)[:, None]
    a = a0[None, :] + amp[None, :] * np.sin(2 * math.pi * cycles[None, :] * k / frames + phases[None, :])
    a[:, free] %= 360.0
    return a


def _substep_angles(scenario: Scenario, angles: np.ndarray, substeps: int) -> np.ndarray:
    u = np.arange(1, substeps) / substeps
    d = joint_deltas(scenario, angles[:-1], angles[1:])
    return (angles[:-1, None, :] + u[None, :, None] * d[:, None, :]).reshape(-1, angles.shape[1])


def _segments(paths: list[str], lengths: list[float], angles: np.ndarray, start: tuple[float, float]) -> np.ndarray:
    return np.stack([forward_kinematics(paths, lengths, list(a), start) for a in angles])


def _moving_obstacle(
    frames_segs: np.ndarray, width: float, height: float, clearance: float, scale: float, rng: np.random.Generator
) -> np.ndarray:
    """Ends (frames + 1, 4) of a segment that oscillates near the limb, clear of it in every frame."""
    n = len(frames_segs)
    k = np.arange(n)[:, None]
    best: tuple[float, np.ndarray] | None = None
    for _ in range(MOVING_CANDIDATES):
        f = int(rng.integers(n))
        e = frames_segs[f, int(rng.integers(frames_segs.shape[1]))]
        c = e[0:2] + rng.random() * (e[2:4] - e[0:2]) + rng.normal(0.0, scale, 2)
        heading = rng.uniform(0, 2 * math.pi)
        sway = rng.uniform(0.3, 1.0) * scale * np.array([math.cos(heading), math.sin(heading)])
        phase = rng.uniform(0, 2 * math.pi)
        ang = rng.uniform(0, math.pi) + rng.uniform(-0.5, 0.5) * np.sin(2 * math.pi * k / (n - 1) + phase)
        half = 0.5 * rng.uniform(0.3, 1.2) * scale * np.hstack([np.cos(ang), np.sin(ang)])
        mid = c[None, :] + sway[None, :] * np.sin(2 * math.pi * k / (n - 1) + phase)
        ends = np.round(np.hstack([mid - half, mid + half]), 6)
        xs, ys = ends[:, [0, 2]], ends[:, [1, 3]]
        if xs.min() < 0 or xs.max() > width or ys.min() < 0 or ys.max() > height:
            continue
        gap = min(float(segment_distances(list(ends[j]), frames_segs[j]).min()) for j in range(n))
        if gap < clearance:
            continue
        if gap < 2 * clearance:  # it comes close to the limb: it matters
            return ends
        if best is None or gap < best[0]:
            best = (gap, ends)
    if best is None:
        raise GeneratorError("no room for a moving obstacle clear of the reference motion")
    return best[1]


def _motion_text(name: str, fps: float, frames: int, leaf_points: np.ndarray, moving: tuple[int, np.ndarray] | None) -> str:
    """A looping motion with a ``keys linear`` keyframe at every frame time, ``0..frames`` (the seam)."""
    times = [repr(k / fps) for k in range(frames + 1)]
    lines = [
        f"# treeik motion: {name}, a reference pose moving smoothly in joint space",
        "# (treeik.bench.motions); every target has a keyframe at every frame time.",
        f"scenario {name}",
        f"duration {times[-1]}",
        "loop",
    ]
    for i in range(leaf_points.shape[1]):
        lines.append(f"target {i + 1} keys linear")
        lines += [f"{t} {x!r} {y!r}" for t, (x, y) in zip(times, leaf_points[:, i].tolist(), strict=True)]
    if moving is not None:
        index, ends = moving
        for end in (1, 2):
            lines.append(f"obstacle {index} {end} keys linear")
            pts = ends[:, 2 * end - 2 : 2 * end].tolist()
            lines += [f"{t} {x!r} {y!r}" for t, (x, y) in zip(times, pts, strict=True)]
    return "\n".join(lines) + "\n"


def make_motion(
    mode: str,
    size: int,
    *,
    obstacles: int = 0,
    frames: int = 240,
    seed: int = 0,
    limits: float | None = None,
    max_step: float = 0.3,
    moving: bool = False,
    fps: float = FPS,
    substeps: int = SUBSTEPS,
    name: str | None = None,
) -> Instance:
    """A generated motion: the limb of ``generate(mode, size, seed=seed, limits=limits)``, moving.

    The reference pose turns no joint by more than ``max_step`` degrees per frame;
    ``obstacles`` static segments (and with ``moving`` one more whose ends move) keep
    a clearance from it in every frame and do not meet it at any of ``substeps``
    sub-steps between frames. The same arguments give the same instance.
    """
    if frames < 2:
        raise GeneratorError(f"frames must be at least 2, not {frames!r}")
    name = name or f"motion-{mode}{size}-s{seed}"
    base_text, doc = generate(mode, size, seed=seed, limits=limits)
    assert doc is not None
    base = Scenario.parse(base_text, name=name)
    paths = base.paths
    lengths = [e.length for e in base.edges]
    mins = np.array([e.min for e in base.edges])
    maxs = np.array([e.max for e in base.edges])
    free = free_joints(base)
    a0 = np.array([e["angle"] for e in doc["edges"]], dtype=float)
    rng = np.random.Generator(np.random.PCG64([seed, 21]))
    angles = _reference_angles(a0, mins, maxs, free, frames, max_step, rng)

    # The board holds every frame's pose with a margin; the start point strictly inside.
    rel = _segments(paths, lengths, angles, (0.0, 0.0))
    pts = np.vstack([rel[..., 0:2].reshape(-1, 2), rel[..., 2:4].reshape(-1, 2)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    margin = max(1.0, 0.1 * float((hi - lo).max()))
    start = (round(margin - float(lo[0]), 3), round(margin - float(lo[1]), 3))
    width = math.ceil((start[0] + hi[0] + margin) * 10) / 10
    height = math.ceil((start[1] + hi[1] + margin) * 10) / 10
    segs = _segments(paths, lengths, angles, start)
    sub = _segments(paths, lengths, _substep_angles(base, angles, substeps), start)
    clearance = max(0.05, 0.25 * min(lengths))
    scale = float(np.mean(lengths))

    # Static obstacles clear of every frame (generate's placement), then of every sub-step.
    obs: list[tuple[float, float, float, float]] = []
    for _ in range(MAX_ROUNDS):
        obs += _obstacles(obstacles - len(obs), segs.reshape(-1, 4), width, height, clearance, scale, rng)
        obs = [o for o in obs if float(segment_distances(list(o), sub.reshape(-1, 4)).min()) > 0.5 * clearance]
        if len(obs) == obstacles:
            break
    else:
        raise GeneratorError(f"could not place {obstacles} obstacles clear of every sub-step of the reference motion")
    move = None
    if moving:
        ends = _moving_obstacle(segs, width, height, clearance, scale, rng)
        move = (len(obs) + 1, ends)
        obs.append(tuple(float(v) for v in ends[0]))  # type: ignore[arg-type]

    leaves = [i for i, p in enumerate(paths) if base.edges[i].leaf]
    edges = [(p, float(n), float(a), float(b)) for p, n, a, b in zip(paths, lengths, mins, maxs, strict=True)]
    header = [
        f"treeik motion benchmark scenario {name}: the limb of "
        f"treeik generate --{mode} {size}{'' if limits is None else f' --limits {limits:g}'} --seed {seed}",
        f"{len(paths)} edges, {len(leaves)} leaves, {len(obs)} obstacles{' (the last one moves)' if moving else ''}; "
        f"obstacles keep at least {clearance:.3g} from the reference pose in every frame.",
        f"Goes with {name}.motion.txt ({frames} frames at {fps:g} fps, reference step <= {max_step:g} degrees).",
    ]
    targets = [(float(x), float(y)) for x, y in segs[0, leaves, 2:4]]
    text = Scenario.from_parts(width, height, start, targets, edges, obs, name=name).to_text(header)
    scenario = Scenario.parse(text, name=f"{name}.txt")
    # Targets: the leaves of the core's own kinematics in the scenario as read back.
    leaf_points = np.stack([scenario.evaluate(a).segments[leaves, 2:4] for a in angles])
    mtext = _motion_text(name, fps, frames, leaf_points, move)
    motion = Motion.parse(mtext, name=f"{name}.motion.txt")
    motion.check(scenario)
    inst = Instance(
        name=name,
        scenario=scenario,
        scenario_text=text,
        motion=motion,
        motion_text=mtext,
        reference=angles[:-1],
        fps=fps,
        seed=seed,
        reference_step=float(joint_steps(scenario, angles).max()),
    )
    problem = verify(inst, substeps=substeps)
    if problem:
        raise GeneratorError(f"{name}: internal error: {problem}")
    return inst


def verify(inst: Instance, *, substeps: int = SUBSTEPS, tolerance: float = 1e-9) -> str | None:
    """What is wrong with an instance's reference motion (None: exact and feasible in every frame, no swept crossing)."""
    times = np.arange(inst.frames + 1) / inst.fps  # the loop's seam too
    angles = np.vstack([inst.reference, inst.reference[:1]])
    rows = [{"time": float(t), "angles": a} for t, a in zip(times, angles, strict=True)]
    r = recheck(inst.scenario, inst.motion, rows, substeps=substeps)
    if r.violations.any():
        return f"the reference pose has violations in frame {int(np.argmax(r.violations > 0))}"
    if r.max_distance.max() > tolerance:
        return f"the reference pose misses its targets by {r.max_distance.max():.3g}"
    if r.swept.any():
        return f"the reference motion meets an obstacle between frames {int(np.argmax(r.swept))} and the next"
    return None


def instance(cls: str | MotionClass, seed: int = 0, *, frames: int | None = None) -> Instance:
    """The instance of a class (by name or value) for a seed; ``frames`` overrides the class's length."""
    c = CLASSES[cls] if isinstance(cls, str) else cls
    n = frames or c.frames
    return make_motion(
        c.mode,
        c.size,
        obstacles=c.obstacles,
        frames=n,
        seed=seed,
        limits=c.limits,
        max_step=c.max_step,
        moving=c.moving,
        name=f"{c.name}-s{seed}" + ("" if n == c.frames else f"-f{n}"),
    )
