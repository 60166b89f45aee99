"""``treeik suite list`` and ``treeik suite write DIR``: the frozen problem suite on the command line."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from treeik.suite.classes import INSTANCES, SUITES, VERSION, suite_classes


def cmd_list(args: argparse.Namespace) -> int:
    """Print the suite's classes (or, with ``--json``, the classes and their generator commands)."""
    classes = suite_classes(args.suite)
    if args.json:
        doc = {
            "suite": args.suite,
            "instances_per_class": INSTANCES,
            "classes": [
                {"name": c.name, "help": c.help, "reachable": c.reachable, "command": c.command(1) + " -o FILE"} for c in classes
            ],
        }
        print(json.dumps(doc, indent=1))
        return 0
    print(f"{args.suite}: {len(classes)} classes x {INSTANCES} instances (seeds 1..{INSTANCES})")
    width = max(len(c.name) for c in classes)
    for c in classes:
        kind = "exact reference" if c.reachable else "no exact pose  "
        print(f"  {c.name:<{width}}  {kind}  {c.help}")
    print(f"instance K of a class: its command with --seed K, e.g. {classes[0].command(1)} -o FILE")
    return 0


def cmd_write(args: argparse.Namespace) -> int:
    """Write the suite's files and manifest into ``args.folder``."""
    from treeik.suite.write import write

    manifest = write(args.folder, args.suite, progress=lambda s: print(s, file=sys.stderr))
    exact = sum(e["exact"] for e in manifest["instances"])
    print(
        f"wrote {len(manifest['instances'])} instances of {args.suite} ({exact} with an exact reference, verified) "
        f"and manifest.json/.csv to {args.folder}; hash {manifest['hash']}"
    )
    return 0


def add_parser(sub: Any) -> None:
    """Register the ``suite`` subcommand on the CLI's subparsers."""
    s = sub.add_parser(
        "suite",
        help="the frozen benchmark suite for optimisers: list its classes or write it as files",
        description=f"The frozen, versioned problem suite ({', '.join(SUITES)}): scenario files with reference "
        "poses and a hashed manifest. Run a solver on it with treeik bench --suite.",
    )
    ss = s.add_subparsers(dest="suite_command", required=True, parser_class=type(s))
    li = ss.add_parser("list", help="the suite's classes")
    li.add_argument("--json", action="store_true", help="print JSON (classes, help, generator command)")
    wr = ss.add_parser("write", help="write every instance, its reference pose and the manifest into DIR")
    wr.add_argument("folder", metavar="DIR", help="folder to write (created; must not hold a suite already)")
    for p in (li, wr):
        p.add_argument("--suite", default=VERSION, choices=sorted(SUITES), help=f"suite version (default {VERSION})")
    li.set_defaults(func=cmd_list)
    wr.set_defaults(func=cmd_write)
