"""Shared fixtures: the example scenes and a small scene with an OBJ mesh beside it."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"

MESH_SCENE = """version = 1

[render]
width = 48
height = 32

[camera]
type = "perspective"
from = [0, 1, -4]
look_at = [0, 0.3, 0]
fov = 45

[materials.red]
diffuse = [0.8, 0.1, 0.1]

[[lights]]
type = "point"
position = [2, 4, -3]
color = [1, 1, 1]

[[objects]]
type = "mesh"
file = "meshes/tetra.obj"
material = "red"

[[objects]]
type = "plane"
normal = [0, 1, 0]
offset = -0.5
"""

TETRA_OBJ = """v -1 -0.5 0
v 1 -0.5 0
v 0 -0.5 1.5
v 0 1.2 0.5
f 1 2 4
f 2 3 4
f 3 1 4
f 1 3 2
"""


@pytest.fixture(scope="session")
def whitted_scene_path() -> Path:
    return SCENES / "whitted_1980.toml"


@pytest.fixture()
def mesh_scene_path(tmp_path: Path) -> Path:
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tetra.obj").write_text(TETRA_OBJ)
    p = tmp_path / "tetra.toml"
    p.write_text(MESH_SCENE)
    return p


def console_script() -> str:
    """The pip-installed `whitted` script of this interpreter's environment."""
    here = Path(sys.executable).parent / ("whitted.exe" if os.name == "nt" else "whitted")
    if here.exists():
        return str(here)
    found = shutil.which("whitted")
    if found is None:
        pytest.fail("the `whitted` console script is not installed (pip install .)")
    return found
