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
