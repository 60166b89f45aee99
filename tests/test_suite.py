"""The frozen benchmark suite: its classes, the written files and their pinned hash, instances by name."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

import pytest
import treeik
from treeik.cli import main
from treeik.suite import classes as suite_classes
from treeik.suite import write as suite_write
from treeik.suite.classes import CLASSES, INSTANCES, VERSION, SuiteError, find_instance, instances, load_instance


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """The whole suite written once through the command line (the one full build of these tests)."""
    folder = tmp_path_factory.mktemp("suite") / "treeik-suite-1"
    assert main(["suite", "write", str(folder)]) == 0
    return folder, json.loads((folder / "manifest.json").read_text(encoding="utf-8"))


def test_list_names_every_class(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["suite", "list"]) == 0
    out = capsys.readouterr().out
    for c in CLASSES:
        assert c.name in out
    assert main(["suite", "list", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["suite"] == VERSION and doc["instances_per_class"] == INSTANCES
    assert [(c["name"], c["reachable"]) for c in doc["classes"]] == [(c.name, c.reachable) for c in CLASSES]
    # Every class's command is the treeik generate line that makes its instances.
    assert all(c["command"].startswith("treeik generate ") for c in doc["classes"])


def test_the_classes_cover_what_the_suite_promises() -> None:
    depths = {c.size for c in CLASSES if c.mode == "depth" and not c.generator.get("limits")}
    assert set(range(2, 9)) <= depths
    chains = [c.size for c in CLASSES if c.mode == "chain"]
    assert min(chains) <= 12 and max(chains) >= 100
    assert any(c.mode == "leaves" for c in CLASSES)
    assert any(c.generator.get("limits") for c in CLASSES)
    assert any(c.generator.get("bend") for c in CLASSES)
    assert any(c.generator.get("hand") for c in CLASSES)
    assert any(c.generator.get("obstacles", 0) >= 400 for c in CLASSES)
    assert any(not c.reachable for c in CLASSES)


def test_written_suite_has_the_pinned_hash_and_exact_references(written: tuple[Path, dict[str, Any]]) -> None:
    folder, manifest = written
    assert manifest["suite"] == VERSION
    assert manifest["hash"] == suite_write.SUITE_HASHES[VERSION]
    assert manifest["hash"] == suite_write.content_hash(manifest["instances"])
    assert len(manifest["instances"]) == len(CLASSES) * INSTANCES
    assert suite_write.read_manifest(folder)["hash"] == manifest["hash"]
    for e in manifest["instances"]:
        text = (folder / e["file"]).read_text(encoding="utf-8")
        assert hashlib.sha256(text.encode()).hexdigest() == e["sha256"]
        ref = (folder / e["reference_file"]).read_text(encoding="utf-8")
        assert hashlib.sha256(ref.encode()).hexdigest() == e["reference_sha256"]
        assert e["exact"] == suite_classes.find_class(e["class"]).reachable
    # Spot-check with the core that the written files are what the manifest says (a few of each class).
    for e in manifest["instances"][:: INSTANCES // 2]:
        sc = treeik.Scenario.load(folder / e["file"])
        assert (sc.dof, len(sc.obstacles)) == (e["edges"], e["obstacles"])
        doc = json.loads((folder / e["reference_file"]).read_text(encoding="utf-8"))
        ev = sc.evaluate([x["angle"] for x in doc["edges"]], objective="squared")
        assert ev.score == e["reference_score"]
        if e["exact"]:
            assert ev.feasible and ev.max_distance <= suite_write.EXACT
    csv_lines = (folder / "manifest.csv").read_text(encoding="utf-8").splitlines()
    assert csv_lines[0].split(",") == list(suite_write.CSV_FIELDS)
    assert len(csv_lines) == 1 + len(manifest["instances"])


def test_write_refuses_a_folder_that_holds_a_suite(
    written: tuple[Path, dict[str, Any]], capsys: pytest.CaptureFixture[str]
) -> None:
    folder, _ = written
    assert main(["suite", "write", str(folder)]) == 2
    assert "already holds a suite" in capsys.readouterr().err


def test_a_tampered_manifest_is_refused(written: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    _, manifest = written
    edited = json.loads(json.dumps(manifest))
    edited["instances"][3]["reference_score"] = 0.5
    (tmp_path / "manifest.json").write_text(json.dumps(edited), encoding="utf-8")
    with pytest.raises(SuiteError, match="hash to"):
        suite_write.read_manifest(tmp_path)
    (tmp_path / "manifest.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(SuiteError, match="not a JSON manifest"):
        suite_write.read_manifest(tmp_path)


def test_a_changed_instance_is_no_longer_the_pinned_suite(monkeypatch: pytest.MonkeyPatch) -> None:
    # One class with one more obstacle than the frozen one: the build refuses to call it treeik-suite-1.
    first = CLASSES[0]
    changed = dataclasses.replace(first, generator={**first.generator, "obstacles": first.generator["obstacles"] + 1})
    monkeypatch.setitem(suite_classes.SUITES, VERSION, (changed,))
    monkeypatch.setitem(suite_write.SUITE_HASHES, VERSION, suite_write.SUITE_HASHES[VERSION])
    with pytest.raises(SuiteError, match="no longer that suite"):
        suite_write.build(VERSION)


def test_a_reference_that_is_not_exact_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    inst = find_instance("full-d2-001")
    text, doc = inst.cls.generate(1)
    doc["edges"][0]["angle"] = float(doc["edges"][0]["angle"]) + 3.0

    cls = dataclasses.replace(inst.cls)
    monkeypatch.setattr(type(cls), "generate", lambda self, seed: (text, doc))
    with pytest.raises(SuiteError, match="not exact"):
        suite_write.instance_files(suite_classes.Instance(cls, 1))


def test_instances_by_name_are_made_by_their_generator() -> None:
    inst = find_instance("chain-12-007")
    assert (inst.cls.name, inst.seed) == ("chain-12", 7)
    a, b = load_instance("chain-12-007"), load_instance("chain-12-007")
    assert a == b and a.dof == 12
    assert load_instance("chain-12-008") != a
    for bad, message in [("nope-001", "unknown class"), ("full-d3", "CLASS-NNN"), ("full-d3-000", "CLASS-NNN")]:
        with pytest.raises(SuiteError, match=message):
            find_instance(bad)


def test_subsets_keep_the_suite_order() -> None:
    some = instances(VERSION, ["chain-12", "full-d2"], 3)
    assert [i.name for i in some] == [f"chain-12-00{k}" for k in (1, 2, 3)] + [f"full-d2-00{k}" for k in (1, 2, 3)]
    with pytest.raises(SuiteError, match="per-class"):
        instances(VERSION, None, 0)
    with pytest.raises(SuiteError, match="unknown suite"):
        instances("treeik-suite-0")
