"""Scene tables and modifiers shared by the tests of weirsph.scene (tests/test_scene_*.py)."""

from __future__ import annotations

import re
import tomllib

from weirsph import builtin_scenes


def builtin_table(name: str) -> dict:
    """A built-in scene as a plain table."""
    return tomllib.loads(builtin_scenes()[name].read_text(encoding="utf-8"))


def tank() -> dict:
    """The hydrostatic tank as a plain table (H = 0.5 m, H/dx = 20, dx = 0.025 m)."""
    return builtin_table("hydrostatic_tank")


def set_path(path: str, value):
    """A modifier that sets a dotted path ('fluid[0].z', 'effects.foo') in a scene table."""

    def modify(d):
        node = d
        parts = path.split(".")
        for p in parts[:-1]:
            m = re.fullmatch(r"(\w+)\[(\d+)\]", p)
            node = node[m.group(1)][int(m.group(2))] if m else node.setdefault(p, {})
        node[parts[-1]] = value

    return modify


def delete_key(key):
    def modify(d):
        del d[key]

    return modify


def assert_refused(data: dict, fragments) -> None:
    """validate(data) raises one SceneError whose one-line message holds every fragment."""
    import pytest

    from weirsph.scene import SceneError, validate

    with pytest.raises(SceneError) as err:
        validate(data)
    msg = str(err.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} missing from: {msg}"
    assert "\n" not in msg
