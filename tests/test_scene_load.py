"""weirsph.scene.load: built-in scenes, files and tables."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scene_tables import tank

from weirsph import SceneError, builtin_scenes, compile_scene, load_scene
from weirsph.particles import FLUID, WALL, WALL_FIRST
from weirsph.scene import reference_depth

BUILTINS = sorted(builtin_scenes())


def test_bad_toml_syntax(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "broken"\ndepth = = 0.5\n', encoding="utf-8")
    with pytest.raises(SceneError) as err:
        load_scene(path)
    msg = str(err.value)
    assert str(path) in msg and "not valid TOML" in msg and "line 2" in msg


def test_scene_file_with_a_byte_order_mark_is_read(tmp_path):
    # editors on Windows start UTF-8 files with a BOM; tomllib alone says "Invalid statement"
    path = tmp_path / "tank.toml"
    path.write_bytes(b"\xef\xbb\xbf" + builtin_scenes()["hydrostatic_tank"].read_bytes())
    s = load_scene(path)
    assert s.data == load_scene("hydrostatic_tank").data
    assert not s.source.startswith("\ufeff")


@pytest.mark.parametrize("content, where", [
    ('name = "réservoir"\ndepth = 0.5\n'.encode("latin-1"), "byte 0xe9 at line 1"),
    (b"depth = 0.5\n\x00\xff\xfe\x80 binary", "byte 0xff at line 2"),
    (bytes(range(128, 256)), "byte 0x80 at line 1, offset 0"),
])
def test_scene_file_not_utf8(content, where, tmp_path):
    path = tmp_path / "scene.toml"
    path.write_bytes(content)
    with pytest.raises(SceneError) as err:
        load_scene(path)
    msg = str(err.value)
    assert msg.startswith(f"scene file {path}: not UTF-8 text ({where}") and "\n" not in msg


def test_unknown_scene_name():
    with pytest.raises(SceneError) as err:
        load_scene("no_such_scene")
    msg = str(err.value)
    assert "'no_such_scene'" in msg and "no built-in scene" in msg
    for name in BUILTINS:
        assert name in msg  # the message lists what exists


def test_file_table_and_name_give_the_same_scene(tmp_path):
    path = tmp_path / "tank.toml"
    path.write_text(builtin_scenes()["hydrostatic_tank"].read_text(encoding="utf-8"), encoding="utf-8")
    a, b, c = load_scene("hydrostatic_tank"), load_scene(path), load_scene(tank())
    assert a.data == b.data == c.data
    assert a.origin == "hydrostatic_tank" and b.origin == str(path) and c.origin == "<python>"


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_scene_validates_and_compiles(name):
    scene = load_scene(name)
    assert scene.name == name and scene["description"]
    c = compile_scene(scene)
    s = c.store
    fl = s.mask(FLUID)
    walls = s.mask(WALL) | s.mask(WALL_FIRST)
    assert fl.sum() == c.n_initial["fluid"] > 0
    assert walls.sum() == c.n_initial["wall"] > 0
    assert s.count(WALL_FIRST) > 0
    (x0, x1), (z0, z1) = scene["domain"]["x"], scene["domain"]["z"]
    assert np.all((s.x > x0) & (s.x < x1) & (s.z > z0) & (s.z < z1))
    assert np.all(np.isfinite(s.rho)) and np.all(s.masses > 0)
    assert c.c0 >= 10 * math.sqrt(2 * 9.81 * reference_depth(scene.data)) * (1 - 1e-12)
    assert "hydrostatic_correction" in c.effects
