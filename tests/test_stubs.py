"""The type stubs of the extension module match the built module (mypy.stubtest)."""

import subprocess
import sys


def test_core_stub_matches_the_extension_module():
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "treeik._core"], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_package_is_typed():
    import importlib.resources

    assert importlib.resources.files("treeik").joinpath("py.typed").is_file()


def _stub_class_properties(name: str) -> list[str]:
    import ast
    import importlib.resources

    tree = ast.parse(importlib.resources.files("treeik").joinpath("_core.pyi").read_text())
    (cls,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == name]
    return [
        f.name
        for f in cls.body
        if isinstance(f, ast.FunctionDef) and any(isinstance(d, ast.Name) and d.id == "property" for d in f.decorator_list)
    ]


def test_statistics_fields_are_one_list_in_the_core_the_binding_and_the_stub():
    # The core's Statistics::FIELDS (checked against the struct by the core's own test) is what the
    # binding exports; the stub declares exactly those properties, in that order, and the class has them.
    import treeik
    from treeik._core import Statistics

    fields = list(Statistics.FIELDS)
    assert fields == list(treeik.STATISTICS_FIELDS)
    assert _stub_class_properties("Statistics") == fields
    engine = treeik.Engine(treeik.load_scenario("report-example"), seed=1)
    (stats,) = engine.step()
    assert list(stats.to_dict()) == fields
    public = {a for a in dir(stats) if not a.startswith("_") and a not in ("FIELDS", "to_dict")}
    assert public == set(fields), "the binding's Statistics has exactly the core's fields"
