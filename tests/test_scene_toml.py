"""weirsph.scene.toml: a scene written as TOML reads back as the same scene."""

from __future__ import annotations

import tomllib

import pytest

from weirsph import builtin_scenes, load_scene
from weirsph.scene import dumps_toml, validate

BUILTINS = sorted(builtin_scenes())


@pytest.mark.parametrize("name", BUILTINS)
def test_toml_round_trip(name):
    for scene in (load_scene(name), load_scene(name, resolution=25, hydrostatic_correction=False, t_end=0.5)):
        text = scene.to_toml()
        again = validate(tomllib.loads(text))
        assert again.data == scene.data
        assert again.to_toml() == text


def test_strings_are_escaped_and_none_left_out():
    text = dumps_toml({"name": 'a "b" \\ c', "x": None, "t": {"k": True, "n": None}, "rows": [{"v": [1, 2.5]}]})
    assert tomllib.loads(text) == {"name": 'a "b" \\ c', "t": {"k": True}, "rows": [{"v": [1, 2.5]}]}
