"""Random scenarios with a known exact pose, for tests and benchmarks.

A limb (full tree, random unbalanced tree or chain) gets random edge lengths and
random joint angles; forward kinematics puts its leaves somewhere, and those
points become the targets, so the random pose is an exact solution (score 0).
Obstacles are random segments that keep a clearance from that pose. With
``unreachable`` some targets are then moved so that no exact pose exists.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from treeik._core import Scenario, TreeikError, forward_kinematics, segment_distances
from treeik._files import for_terminal

#: Modes of ``generate`` and the matching command-line flags.
MODES = ("depth", "leaves", "chain")

#: Most edges a generated limb may have (a full tree of depth 15 has 65,534; scenarios may hold 65,536).
MAX_EDGES = 65_534
#: Most obstacles a generated scenario may have.
MAX_OBSTACLES = 100_000
#: Rejected obstacle candidates in a row before the generator gives up.
MAX_REJECTIONS = 5_000


class GeneratorError(TreeikError):
    """The generator's parameters are invalid or cannot be met (e.g. no room for the obstacles)."""


@dataclass(frozen=True)
class _Limb:
    paths: list[str]  # depth-first order
    lengths: np.ndarray
    mins: np.ndarray
    maxs: np.ndarray
    angles: np.ndarray


def _full_tree(depth: int) -> list[str]:
    paths: list[str] = []

    def visit(p: str) -> None:
        paths.append(p)
        if len(p) < depth:
            visit(p + "L")
            visit(p + "R")

    visit("L")
    visit("R")
    return paths


def breadth_first_tree(edges: int) -> str:
    """A scenario text for load tests: the first ``edges`` edge paths of a full binary tree, breadth
    first, on a 1000 x 1000 board with every target at one point (a heavy upload, not a puzzle)."""
    paths = ["L", "R"]
    i = 0
    while len(paths) < edges:
        paths += [paths[i] + "L", paths[i] + "R"]
        i += 1
    paths = paths[:edges]
    inner = {p[:-1] for p in paths}
    leaves = sum(p not in inner for p in paths)
    lines = ["1000", "1000", "500 500"] + ["500 600"] * leaves + [f"{p} 1 -10 10" for p in paths]
    return "\n".join(lines) + "\n"


def _random_tree(leaves: int, rng: np.random.Generator) -> set[str]:
    """A random binary tree with ``leaves`` leaves: split random leaves until there are enough.

    Between splits a leaf is sometimes extended by a single child, so nodes with
    one child (chains inside the tree) occur as well.
    """
    if leaves == 1:
        return {"L"}
    paths = {"L", "R"}
    tips = ["L", "R"]
    while len(tips) < leaves:
        i = int(rng.integers(len(tips)))
        tip = tips[i]
        if rng.random() < 0.25:
            side = "L" if rng.random() < 0.5 else "R"
            paths.add(tip + side)
            tips[i] = tip + side
            continue
        paths.update((tip + "L", tip + "R"))
        tips[i : i + 1] = [tip + "L", tip + "R"]
    return paths


def _depth_first(paths: set[str]) -> list[str]:
    order: list[str] = []

    def visit(p: str) -> None:
        if p in paths:
            order.append(p)
            visit(p + "L")
            visit(p + "R")

    visit("L")
    visit("R")
    return order


def command_line(
    mode: str,
    size: int,
    obstacles: int,
    seed: int,
    limits: float | None = None,
    unreachable: float | None = None,
    hand: int | None = None,
    bend: float | None = None,
) -> str:
    """The ``treeik generate`` command (without ``-o``) that makes this scenario."""
    parts = [f"treeik generate --{mode} {size}"]
    if hand is not None:
        parts.append(f"--hand {hand}")
    parts.append(f"--obstacles {obstacles}")
    if limits is not None:
        parts.append(f"--limits {limits:g}")
    if bend is not None:
        parts.append(f"--bend {bend:g}")
    if unreachable is not None:
        parts.append(f"--unreachable {unreachable:g}")
    parts.append(f"--seed {seed}")
    return " ".join(parts)


def _check(
    mode: str,
    size: int,
    obstacles: int,
    seed: int,
    limits: float | None,
    unreachable: float | None,
    hand: int | None = None,
    bend: float | None = None,
) -> None:
    if mode not in MODES:
        raise GeneratorError(f"mode must be one of {', '.join(MODES)}, not {mode!r}")
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise GeneratorError(f"--{mode} must be a whole number >= 1, not {size!r}")
    if hand is not None:
        if mode != "chain":
            raise GeneratorError("--hand goes with --chain only (a hand on the chain's last edge)")
        if isinstance(hand, bool) or not isinstance(hand, int) or not 1 <= hand <= 10:
            raise GeneratorError(f"--hand must be a whole number in 1..10, not {hand!r}")
    if bend is not None:
        if limits is not None:
            raise GeneratorError("--bend and --limits cannot be combined (--bend is for free joints)")
        if not (math.isfinite(bend) and 0 < bend < 180):
            raise GeneratorError(f"--bend must be a number of degrees in (0, 180), not {bend!r}")
    edges = {"depth": 2 ** (size + 1) - 2 if size < 20 else MAX_EDGES + 1, "leaves": 2 * size, "chain": size}[mode]
    edges += 0 if hand is None else 2 ** (hand + 1) - 2
    if edges > MAX_EDGES:
        raise GeneratorError(f"--{mode} {size} makes more than {MAX_EDGES} edges")
    if isinstance(obstacles, bool) or not isinstance(obstacles, int) or not 0 <= obstacles <= MAX_OBSTACLES:
        raise GeneratorError(f"--obstacles must be a whole number in 0..{MAX_OBSTACLES}, not {obstacles!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise GeneratorError(f"--seed must be a whole number >= 0, not {seed!r}")
    if limits is not None and not (math.isfinite(limits) and 0 < limits < 180):
        raise GeneratorError(f"--limits must be a number of degrees in (0, 180), not {limits!r}")
    if unreachable is not None and not (math.isfinite(unreachable) and 0 < unreachable <= 10):
        raise GeneratorError(f"--unreachable must be a number in (0, 10], not {unreachable!r}")


def _limb(
    mode: str,
    size: int,
    limits: float | None,
    rng: np.random.Generator,
    hand: int | None = None,
    bend: float | None = None,
) -> _Limb:
    if mode == "depth":
        paths = _full_tree(size)
    elif mode == "leaves":
        paths = _depth_first(_random_tree(size, rng))
    else:
        paths = ["L" * n for n in range(1, size + 1)]
        if hand is not None:  # a full tree of depth ``hand`` on the chain's tip
            tip = paths[-1]
            paths += [tip + p for p in _full_tree(hand)]
    e = len(paths)
    lengths = np.round(rng.uniform(0.5, 2.0, e), 2)
    if limits is None and bend is not None:
        # Nearly stretched: a root edge points anywhere, every other joint bends at most ``bend`` degrees.
        mins = np.zeros(e)
        maxs = np.full(e, 360.0)
        turns = rng.uniform(-bend, bend, e)
        roots = np.array([len(p) == 1 for p in paths])
        angles = np.round(np.where(roots, rng.uniform(0.0, 360.0, e), turns), 2) % 360.0
    elif limits is None:
        mins = np.zeros(e)
        maxs = np.full(e, 360.0)
        angles = np.round(rng.uniform(0.0, 360.0, e), 2) % 360.0
    else:
        # A root edge's range is centred on a random direction (else every limb would point along +y);
        # every other joint bends at most ``limits`` degrees either way.
        centres = np.array([float(rng.integers(0, 360)) if len(p) == 1 else 0.0 for p in paths])
        mins, maxs = centres - limits, centres + limits
        # Reference angles strictly inside the limits, so the pose is not pinned to a bound.
        angles = np.round(centres + rng.uniform(-0.9, 0.9, e) * limits, 2)
    return _Limb(paths, lengths, mins, maxs, angles)


def generate(
    mode: str,
    size: int,
    *,
    obstacles: int = 0,
    seed: int = 0,
    limits: float | None = None,
    unreachable: float | None = None,
    clearance: float | None = None,
    scenario_name: str = "<generated>",
    hand: int | None = None,
    bend: float | None = None,
) -> tuple[str, dict[str, Any] | None]:
    """A random scenario as text, and its reference pose as a solution document.

    ``mode`` is ``"depth"`` (a full tree of depth ``size``), ``"leaves"`` (a random
    unbalanced binary tree with ``size`` leaves) or ``"chain"`` (``size`` edges in a
    row). The reference pose is exact (score 0, no violations) unless
    ``unreachable`` is given: then some targets are moved out of reach and the
    document holds the pose from before the move, with its score (> 0) in the
    moved scenario. Obstacles keep at least ``clearance`` from every edge of the
    reference pose (default: a quarter of the shortest edge, at least 0.05).
    With ``mode="chain"``, ``hand`` puts a full tree of that depth on the chain's
    last edge; ``bend`` (free joints only) makes the reference pose nearly
    stretched: every joint but a root edge's bends at most ``bend`` degrees.
    The result is the same for the same arguments.
    """
    _check(mode, size, obstacles, seed, limits, unreachable, hand, bend)
    if clearance is not None and not (math.isfinite(clearance) and clearance > 0):
        raise GeneratorError(f"clearance must be a positive number, not {clearance!r}")
    rng = np.random.Generator(np.random.PCG64(seed))
    limb = _limb(mode, size, limits, rng, hand, bend)
    paths = limb.paths
    segs = forward_kinematics(paths, list(limb.lengths), list(limb.angles))
    known = set(paths)
    leaves = [i for i, p in enumerate(paths) if p + "L" not in known and p + "R" not in known]
    leaf_ends = segs[leaves, 2:4].copy()
    targets = leaf_ends.copy()

    notes: list[str] = []
    bound = 0.0
    if unreachable is not None:
        bound, notes = _move_targets(limb, leaves, targets, unreachable, rng)

    # Board: the pose and the targets with a margin on every side; the start point strictly inside.
    pts = np.vstack([segs[:, 0:2], segs[:, 2:4], targets, [[0.0, 0.0]]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    margin = max(1.0, 0.1 * float((hi - lo).max()))
    start = np.round(margin - lo, 3)
    width = math.ceil((start[0] + hi[0] + margin) * 10) / 10
    height = math.ceil((start[1] + hi[1] + margin) * 10) / 10
    # The pose from the start point, by the core's kinematics (the reference pose scores 0 exactly).
    segs_abs = forward_kinematics(paths, list(limb.lengths), list(limb.angles), (float(start[0]), float(start[1])))

    if clearance is None:
        clearance = max(0.05, 0.25 * float(limb.lengths.min()))
    obs = _obstacles(obstacles, segs_abs, width, height, clearance, float(limb.lengths.mean()), rng)

    # Exact targets: the leaf ends of the posed limb (moved as above when unreachable).
    final_targets = segs_abs[leaves, 2:4] + (targets - leaf_ends)

    header = [
        f"treeik scenario generated by: {command_line(mode, size, obstacles, seed, limits, unreachable, hand, bend)}",
        f"{len(paths)} edges, {len(leaves)} leaves, {obstacles} obstacles; "
        + (
            "free joints" + ("" if bend is None else f", reference pose bent at most {bend:g} degrees per joint")
            if limits is None
            else f"joints limited to +-{limits:g} degrees (root edges about a random direction)"
        ),
        f"Obstacles keep at least {clearance:.3g} from every edge of the generator's reference pose.",
    ]
    if unreachable is None:
        header.append("Exactly solvable: the reference pose (score 0, no violations) is in the .solution.json beside it.")
    else:
        header += [
            "NO EXACT POSE EXISTS: targets were moved after the reference pose was built:",
            *notes,
            f"So every pose has a linear score of at least {math.floor(bound * 1e6) / 1e6:g}.",
            "The pose from before the move (feasible, score > 0) is in the .reference.json beside it.",
        ]
    sc = Scenario.from_parts(
        width,
        height,
        (float(start[0]), float(start[1])),
        [(float(x), float(y)) for x, y in final_targets],
        [(p, float(n), float(lo), float(hi)) for p, n, lo, hi in zip(paths, limb.lengths, limb.mins, limb.maxs, strict=True)],
        obs,
        name=scenario_name,
    )
    text = sc.to_text(header)
    from treeik.solution import solution_document

    doc = solution_document(sc, [float(a) for a in limb.angles], seed=seed, preset="reference")
    if unreachable is None and (doc["violations"] != 0 or doc["max_distance"] > 1e-9):
        raise GeneratorError(f"internal error: the reference pose is not exact ({doc['max_distance']}, {doc['violations']})")
    return text, doc


def _move_targets(
    limb: _Limb, leaves: list[int], targets: np.ndarray, factor: float, rng: np.random.Generator
) -> tuple[float, list[str]]:
    """Move targets (in place, start point at the origin) so no exact pose exists.

    If two leaves hang from the same joint, their targets are pulled apart about
    their midpoint to ``(1 + factor)`` times the sum of the two leaf edges'
    lengths; and the target of one other leaf (or of the only leaf) is pushed
    out along the ray from the start point to ``(1 + factor)`` times the length of
    its path. Returns a lower bound of the linear score and lines for the header.
    """
    paths, lengths = limb.paths, limb.lengths
    index = {p: i for i, p in enumerate(paths)}
    leaf_paths = [paths[i] for i in leaves]
    leaf_at = {p: k for k, p in enumerate(leaf_paths)}
    notes: list[str] = []
    bound = 0.0
    used: set[int] = set()
    pairs = [(k, leaf_at[p[:-1] + "R"]) for k, p in enumerate(leaf_paths) if p.endswith("L") and p[:-1] + "R" in leaf_at]
    if pairs:
        a, b = pairs[int(rng.integers(len(pairs)))]
        la, lb = lengths[leaves[a]], lengths[leaves[b]]
        mid = (targets[a] + targets[b]) / 2
        v = targets[b] - targets[a]
        n = float(np.hypot(*v))
        if n < 1e-9:
            ang = rng.uniform(0, 2 * math.pi)
            v, n = np.array([math.cos(ang), math.sin(ang)]), 1.0
        half = (1 + factor) * (la + lb) / 2
        targets[a], targets[b] = mid - v / n * half, mid + v / n * half
        bound += factor * (la + lb)
        used.update((a, b))
        notes.append(
            f"- the targets of sibling leaves {leaf_paths[a]} and {leaf_paths[b]} are {2 * half:.6g} apart, "
            f"but the leaves reach at most {la + lb:.6g} apart: their distances sum to at least "
            f"{factor * (la + lb):.6g};"
        )
    rest = [k for k in range(len(leaves)) if k not in used]
    if rest:
        k = rest[int(rng.integers(len(rest)))]
        p = leaf_paths[k]
        reach = float(sum(lengths[index[p[:n]]] for n in range(1, len(p) + 1)))
        v = targets[k]
        n = float(np.hypot(*v))
        if n < 1e-9:
            ang = rng.uniform(0, 2 * math.pi)
            v, n = np.array([math.cos(ang), math.sin(ang)]), 1.0
        targets[k] = v / n * (1 + factor) * reach
        bound += factor * reach
        notes.append(
            f"- the target of leaf {p} is {(1 + factor) * reach:.6g} from the start point, but its path is "
            "only "
            f"{reach:.6g} long: its distance is at least {factor * reach:.6g};"
        )
    return bound, notes


def _obstacles(
    count: int,
    pose: np.ndarray,
    width: float,
    height: float,
    clearance: float,
    scale: float,
    rng: np.random.Generator,
) -> list[tuple[float, float, float, float]]:
    """``count`` random segments on the board, each at least ``clearance`` from every edge of ``pose``.

    Half of the candidates are centred anywhere on the board, half near a random
    edge of the pose (so obstacles matter); each is kept only if it is far enough
    from the pose after rounding.
    """
    out: list[tuple[float, float, float, float]] = []
    rejected = 0
    while len(out) < count:
        if rejected >= MAX_REJECTIONS:
            raise GeneratorError(
                f"could only place {len(out)} of {count} obstacles at least {clearance:.3g} from the limb: "
                f"{MAX_REJECTIONS} candidates in a row were too close or off the board; "
                "ask for fewer obstacles"
            )
        rejected += 1
        if rng.random() < 0.5:
            c = rng.uniform((0.0, 0.0), (width, height))
        else:
            e = pose[int(rng.integers(len(pose)))]
            t = rng.random()
            c = e[0:2] + t * (e[2:4] - e[0:2]) + rng.normal(0.0, scale, 2)
        length = rng.uniform(0.3, 1.5) * scale
        ang = rng.uniform(0, math.pi)
        h = 0.5 * length * np.array([math.cos(ang), math.sin(ang)])
        seg = np.round(np.concatenate([c - h, c + h]), 3)
        if seg[[0, 2]].min() < 0 or seg[[0, 2]].max() > width or seg[[1, 3]].min() < 0 or seg[[1, 3]].max() > height:
            continue
        if float(segment_distances(list(seg), pose).min()) < clearance:
            continue
        out.append((float(seg[0]), float(seg[1]), float(seg[2]), float(seg[3])))
        rejected = 0
    return out


def companion_path(output: str | Path, unreachable: bool) -> Path:
    """Where the reference pose of scenario file ``output`` is written."""
    p = Path(output)
    return p.with_name(p.stem + (".reference.json" if unreachable else ".solution.json"))


def cmd_generate(args: argparse.Namespace) -> int:
    """Run ``treeik generate``: write the scenario and its reference pose beside it."""
    import json

    from treeik._atomic import write_atomic
    from treeik._files import check_outputs

    mode = next(m for m in MODES if getattr(args, m) is not None)
    check_outputs([args.output, companion_path(args.output, args.unreachable is not None)])
    text, doc = generate(
        mode,
        getattr(args, mode),
        obstacles=args.obstacles,
        seed=args.seed,
        limits=args.limits,
        unreachable=args.unreachable,
        scenario_name=str(args.output),
        hand=args.hand,
        bend=args.bend,
    )
    files = [(Path(args.output), text)]
    if doc is not None:
        files.append((companion_path(args.output, args.unreachable is not None), json.dumps(doc, indent=2) + "\n"))
    for path, data in files:
        try:
            write_atomic(path, data)
        except OSError as e:
            raise GeneratorError(f"{path}: cannot write: {e.strerror or e}") from None
        print(f"wrote {for_terminal(str(path))}", file=sys.stderr)
    return 0


def add_parser(sub: Any) -> None:
    """Register the ``generate`` subcommand on the CLI's subparsers."""
    g = sub.add_parser(
        "generate",
        help="make a random scenario with a known exact pose",
        description="Make a random scenario from a random pose (so an exact pose is known) and write "
        "the pose beside it as NAME.solution.json (NAME.reference.json with --unreachable).",
    )
    shape = g.add_mutually_exclusive_group(required=True)
    shape.add_argument("--depth", type=int, metavar="D", help="a full binary tree of depth D")
    shape.add_argument("--leaves", type=int, metavar="K", help="a random unbalanced binary tree with K leaves")
    shape.add_argument("--chain", type=int, metavar="N", help="a chain of N edges (L, LL, LLL, ...)")
    g.add_argument("--obstacles", type=int, default=0, metavar="M", help="number of obstacle segments (default 0)")
    g.add_argument(
        "--limits",
        type=float,
        metavar="DEG",
        help="limit every joint to +-DEG degrees (default: free joints)",
    )
    g.add_argument("--hand", type=int, metavar="H", help="with --chain: a full tree of depth H on the chain's last edge")
    g.add_argument(
        "--bend",
        type=float,
        metavar="DEG",
        help="free joints, nearly stretched: every joint but the roots bends at most DEG degrees in the reference pose",
    )
    g.add_argument(
        "--unreachable",
        type=float,
        metavar="R",
        help="move targets out of reach by a factor 1+R so that no exact pose exists",
    )
    g.add_argument("--seed", type=int, required=True, metavar="S", help="random seed (same seed, same file)")
    g.add_argument("-o", "--output", required=True, metavar="FILE", help="scenario file to write")
    g.set_defaults(func=cmd_generate)
