"""The type stubs (`_whitted.pyi`) describe the compiled module as it is."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_stubs_match_the_extension(tmp_path):
    pytest.importorskip("mypy")
    # Run in an empty directory: the installed package is checked, and mypy's cache stays there.
    r = subprocess.run([sys.executable, "-m", "mypy.stubtest", "whitted._whitted"],
                       capture_output=True, text=True, timeout=170, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_package_is_typed():
    import importlib.resources

    assert importlib.resources.files("whitted").joinpath("py.typed").is_file()
    assert importlib.resources.files("whitted").joinpath("_whitted.pyi").is_file()
