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


@pytest.mark.parametrize("name", ["two\nlines", "tab\there", "bell\x07", "\x1f", "del\x7f", "nul\x00", "cr\r\b\f",
                                  "é ü ∂ 水"])
def test_control_characters_are_escaped(name):
    """A name with a newline or another control character (--set 'name="a\\nb"') once went
    into the run file raw: TOML that no reader takes, so the run could not be read back."""
    text = dumps_toml({"name": name, "figures": [name]})
    assert text.count("\n") == 2  # one line a key
    assert tomllib.loads(text) == {"name": name, "figures": [name]}
    scene = load_scene("hydrostatic_tank", name=name)
    assert validate(tomllib.loads(scene.to_toml())).data == scene.data
