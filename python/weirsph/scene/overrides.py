"""Changing a scene's keys: dotted key paths (``--set fluid[0].velocity=[0.1, 0]``), their
values parsed as TOML, and overrides applied to a validated scene (which re-validates)."""

from __future__ import annotations

import re
import tomllib

from .schema import EFFECTS, TOP, SceneError

__all__ = ["parse_value", "set_key"]


def set_key(data: dict, key: str, value) -> None:
    """Set a (dotted) key such as 'resolution', 'effects.wall_repulsion' or 'fluid[0].velocity'.

    A bare effect name like 'hydrostatic_correction' means effects.<name>.  Unknown names
    inside tables are left for :func:`validate` to report; a path that cannot exist (an index
    out of range, a key below a plain value) is a :class:`SceneError` here.
    """
    parts = key.split(".")
    if len(parts) == 1 and key not in TOP and key in EFFECTS:
        parts = ["effects", key]
    if parts[0].split("[", 1)[0] not in TOP:
        raise SceneError(f"unknown key '{key}' (value {value!r}); top-level keys: {', '.join(sorted(TOP))}")
    node = data
    done = ""  # the part of the path walked so far
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?", part)
        if m is None:
            raise SceneError(f"key '{key}': {part!r} is not a key name (write name or name[index])")
        if isinstance(node, list) and node and all(isinstance(item, dict) for item in node):
            raise SceneError(f"key '{key}': '{done}' is an array of {len(node)} table(s): name one by its "
                             f"index, e.g. '{done}[0].{'.'.join(parts[k:])}'")
        if not isinstance(node, dict):
            shown = repr(node) if len(repr(node)) <= 60 else repr(node)[:57] + "..."
            raise SceneError(f"key '{key}': '{done}' is a value ({shown}), not a table")
        name, idx = m.group(1), m.group(2)
        here = f"{done}.{name}" if done else name
        if idx is None:
            if last:
                node[name] = value
                return
            node = node.setdefault(name, {})
        else:
            items = node.get(name)
            if not isinstance(items, list):
                raise SceneError(f"key '{key}': '{here}' is not an array of tables")
            i = int(idx)
            if i >= len(items):
                raise SceneError(f"key '{key}': index {i} out of range ('{here}' has {len(items)} entries)")
            if last:
                items[i] = value
                return
            node = items[i]
            here = f"{here}[{i}]"
        done = here


def parse_value(text: str):
    """Parse a --set value as a TOML value; bare words stay strings."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
