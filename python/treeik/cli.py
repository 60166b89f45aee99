"""The ``treeik`` command line.

Exit status: 0 success, 1 a run ended without meeting its goal, 2 bad input
(a malformed file, an unknown option value), 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from treeik._core import Scenario, TreeikError

EXIT_OK = 0
EXIT_UNSOLVED = 1
EXIT_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors also exit 2, without a traceback
        self.print_usage(sys.stderr)
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def _summary(sc: Scenario) -> str:
    edges = sc.edges
    free = sum(e.free for e in edges)
    return (
        f"{sc.name}: ok: {sc.dof} edges, {len(sc.leaves)} leaves, depth {sc.depth}, "
        f"{len(sc.obstacles)} obstacles, {free} free and {len(edges) - free} limited joints, "
        f"board {sc.width:g} x {sc.height:g}"
    )


def cmd_validate(args: argparse.Namespace) -> int:
    status = EXIT_OK
    for f in args.files:
        try:
            sc = Scenario.load(f)
        except TreeikError as e:
            print(str(e), file=sys.stderr)
            status = EXIT_INPUT
            continue
        print(_summary(sc))
        reach = sc.reach
        for leaf, (tx, ty), r in zip(sc.leaves, sc.targets, reach):
            d = ((tx - sc.start[0]) ** 2 + (ty - sc.start[1]) ** 2) ** 0.5
            if d > r + 1e-9:
                print(
                    f"{sc.name}: warning: target ({tx:g}, {ty:g}) of leaf {leaf} is {d:.6g} from the start, "
                    f"farther than the {r:.6g} its path can reach: no pose touches it",
                    file=sys.stderr,
                )
        sx, sy = sc.start
        if sx in (0, sc.width) or sy in (0, sc.height):
            print(f"{sc.name}: warning: the start point lies on the border (a wall)", file=sys.stderr)
    return status


def cmd_render(args: argparse.Namespace) -> int:
    from treeik import render
    from treeik._atomic import write_atomic
    from treeik.solution import read_solution

    sc = Scenario.load(args.file)
    limbs = []
    if args.solution:
        angles = read_solution(args.solution, sc)
        ev = sc.evaluate(angles, walls=not args.no_walls)
        limbs.append((ev.segments.tolist(), ev.feasible))
    write_atomic(args.output, render.svg(sc, limbs, walls=not args.no_walls))
    print(f"wrote {args.output}", file=sys.stderr)
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="treeik", description="Inverse kinematics for planar binary-tree limbs.")
    p.add_argument("--version", action="version", version=f"treeik {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    v = sub.add_parser("validate", help="check scenario files and summarise them")
    v.add_argument("files", nargs="+", metavar="FILE")
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser("render", help="draw a scenario (and a solution) as SVG")
    r.add_argument("file", metavar="FILE")
    r.add_argument("--solution", metavar="SOLUTION.json", help="a solution JSON to draw on the board")
    r.add_argument("-o", "--output", required=True, metavar="OUT.svg")
    r.add_argument("--no-walls", action="store_true", help="do not count the board's borders as obstacles")
    r.set_defaults(func=cmd_render)

    from treeik.sweep import report, runner

    runner.add_parser(sub)
    report.add_parser(sub)
    return p


def _version() -> str:
    from treeik import __version__

    return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``treeik`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except TreeikError as e:
        print(f"treeik: {e}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("treeik: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
