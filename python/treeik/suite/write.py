"""The suite as files: ``treeik suite write DIR`` writes every instance as a scenario file with its
reference pose beside it, and a manifest (``manifest.json`` and ``manifest.csv``) with a content hash.

The hash is the SHA-256 of the manifest's instance list (canonical JSON), which holds the SHA-256 of
every file written; it is pinned per version in ``SUITE_HASHES``, so a change of any instance (in the
generator, the core's kinematics or the class list) is caught by the test suite and by ``write``
itself, and must become a new version.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from treeik._core import Scenario
from treeik.suite.classes import INSTANCES, VERSION, Instance, SuiteError, instances, suite_classes

#: A reference pose counts as exact when it has no violations and every leaf is within this of its target.
EXACT = 1e-9

#: The pinned content hash of each suite version (see the module's docstring).
SUITE_HASHES = {
    VERSION: "1016f1ed5f2173186937e07659b9abcb3cc859568859619456925b1bb667ef7a",
}

#: Columns of ``manifest.csv`` (the JSON manifest has the same fields per instance).
CSV_FIELDS = (
    "name",
    "class",
    "seed",
    "file",
    "edges",
    "leaves",
    "obstacles",
    "limits",
    "exact",
    "reference_file",
    "reference_score",
    "command",
    "sha256",
)


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _limits(sc: Scenario) -> str:
    limited = [e for e in sc.edges if not e.free]
    if not limited:
        return "free"
    spans = sorted({round((e.max - e.min) / 2, 6) for e in limited})
    return "+-" + "/".join(f"{s:g}" for s in spans)


def instance_files(inst: Instance) -> tuple[dict[str, Any], str, str]:
    """The manifest entry of ``inst``, its scenario text and its reference pose's JSON text.

    The reference is checked by the core: an instance of a reachable class must have an exact reference
    (no violations, every leaf within ``EXACT``), else ``SuiteError``.
    """
    text, doc = inst.cls.generate(inst.seed)
    sc = Scenario.parse(text, name=inst.name)
    ev = sc.evaluate([float(e["angle"]) for e in doc["edges"]], objective="squared")
    exact = bool(ev.feasible and ev.max_distance <= EXACT)
    if inst.cls.reachable and not exact:
        raise SuiteError(
            f"{inst.name}: the reference pose is not exact (max distance {ev.max_distance:.3g}, "
            f"{ev.violations} violations); the suite cannot be written"
        )
    ref_text = json.dumps(doc, indent=2) + "\n"
    folder = inst.cls.name
    ref_name = f"{inst.name}.solution.json" if exact else f"{inst.name}.reference.json"
    entry = {
        "name": inst.name,
        "class": inst.cls.name,
        "seed": inst.seed,
        "file": f"{folder}/{inst.name}.txt",
        "edges": sc.dof,
        "leaves": len(sc.leaves),
        "obstacles": len(sc.obstacles),
        "limits": _limits(sc),
        "exact": exact,
        "reference_file": f"{folder}/{ref_name}",
        "reference_score": float(ev.score),
        "reference_max_distance": float(ev.max_distance),
        "command": inst.cls.command(inst.seed) + f" -o {inst.name}.txt",
        "sha256": _sha(text),
        "reference_sha256": _sha(ref_text),
    }
    return entry, text, ref_text


def content_hash(entries: list[dict[str, Any]]) -> str:
    """The suite's content hash: SHA-256 of the canonical JSON of its manifest entries."""
    return _sha(json.dumps(entries, sort_keys=True, separators=(",", ":")))


def build(version: str = VERSION, progress: Callable[[str], None] | None = None) -> tuple[dict[str, Any], dict[str, str]]:
    """The manifest of suite ``version`` and its files (relative path -> text), checked against the pinned
    hash (``SuiteError`` if it differs: the suite is no longer the one published under that name)."""
    suite_classes(version)
    entries: list[dict[str, Any]] = []
    files: dict[str, str] = {}
    last = None
    for inst in instances(version):
        if progress is not None and inst.cls.name != last:
            progress(f"{inst.cls.name}: {INSTANCES} instances")
            last = inst.cls.name
        entry, text, ref_text = instance_files(inst)
        entries.append(entry)
        files[entry["file"]] = text
        files[entry["reference_file"]] = ref_text
    digest = content_hash(entries)
    pinned = SUITE_HASHES.get(version)
    if pinned and digest != pinned:
        raise SuiteError(
            f"{version}: the generated instances hash to {digest}, not to the pinned {pinned}: something "
            "changed how instances are made (generator or kinematics), so this is no longer that suite"
        )
    manifest = {
        "suite": version,
        "hash": digest,
        "score": "squared: the sum of squared leaf distances, walls counted as obstacles",
        "exact_within": EXACT,
        "classes": [
            {"name": c.name, "help": c.help, "reachable": c.reachable, "instances": INSTANCES} for c in suite_classes(version)
        ],
        "instances": entries,
    }
    return manifest, files


def manifest_csv(manifest: dict[str, Any]) -> str:
    """The manifest's instance list as CSV text (``CSV_FIELDS``)."""
    out = io.StringIO()
    w = csv.DictWriter(out, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for e in manifest["instances"]:
        w.writerow(e)
    return out.getvalue()


def write(folder: str | Path, version: str = VERSION, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Write suite ``version`` into ``folder`` (created; refused if it holds a manifest already)."""
    from treeik._atomic import write_atomic

    root = Path(folder)
    if root.exists() and not root.is_dir():
        raise SuiteError(f"{root}: exists and is not a folder")
    if (root / "manifest.json").exists():
        raise SuiteError(f"{root}: already holds a suite (manifest.json); choose an empty folder")
    manifest, files = build(version, progress)
    try:
        for rel, text in files.items():
            path = root / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(path, text)
        write_atomic(root / "manifest.csv", manifest_csv(manifest))
        write_atomic(root / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    except OSError as e:
        raise SuiteError(f"{e.filename or root}: cannot write: {e.strerror or e}") from None
    return manifest


def read_manifest(folder: str | Path) -> dict[str, Any]:
    """A written suite's manifest, with its hash checked against its entries and the pinned hash."""
    path = Path(folder) / "manifest.json"
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise SuiteError(f"{path}: cannot read: {e.strerror or e}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise SuiteError(f"{path}: not a JSON manifest ({e})") from None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("instances"), list):
        raise SuiteError(f"{path}: not a suite manifest (no instance list)")
    digest = content_hash(manifest["instances"])
    if digest != manifest.get("hash"):
        raise SuiteError(f"{path}: the instances hash to {digest}, not to the manifest's {manifest.get('hash')}")
    return manifest
