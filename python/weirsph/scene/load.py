"""Loading a scene: a built-in name, a TOML file or a table, with keyword overrides."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path

from .overrides import parse_value, set_key
from .schema import SceneError
from .validate import Scene, validate

__all__ = ["apply_overrides", "builtin_scenes", "load_scene", "read_text"]

_BOM = b"\xef\xbb\xbf"


def read_text(path: str | Path, what: str = "scene file") -> str:
    """The text of a TOML file: UTF-8 (as TOML requires), a leading byte-order mark dropped
    (editors on Windows write one); anything else is a :class:`SceneError` naming the file."""
    raw = Path(path).read_bytes()
    if raw.startswith(_BOM):
        raw = raw[len(_BOM):]
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw.count(b"\n", 0, e.start) + 1
        raise SceneError(
            f"{what} {path}: not UTF-8 text (byte 0x{raw[e.start]:02x} at line {line}, offset {e.start}); "
            f"save it as UTF-8"
        ) from None


def builtin_scenes() -> dict[str, Path]:
    """Built-in scene names and their files."""
    root = resources.files("weirsph") / "scenes"
    return {p.name[:-5]: Path(str(p)) for p in root.iterdir() if p.name.endswith(".toml")}


def load_scene(scene: str | Path | dict | Scene, **values) -> Scene:
    """Load a built-in scene by name, a TOML file, or a table; ``values`` override keys.

    >>> scene = load_scene("hydrostatic_tank", resolution=30, hydrostatic_correction=False)
    """
    if isinstance(scene, Scene):
        return scene.with_values(**values) if values else scene
    if isinstance(scene, dict):
        data, source, origin = copy.deepcopy(scene), "", "<python>"
    else:
        builtins = builtin_scenes()
        path = builtins.get(str(scene)) if str(scene) in builtins else Path(scene)
        if not path.is_file():
            raise SceneError(
                f"scene {str(scene)!r}: no such file and no built-in scene of that name "
                f"(built-in: {', '.join(sorted(builtins))})"
            )
        source = read_text(path, "scene file")
        try:
            data = tomllib.loads(source)
        except tomllib.TOMLDecodeError as e:
            raise SceneError(f"scene file {path}: not valid TOML: {e}") from None
        origin = str(scene) if str(scene) in builtins else str(path)
    for k, v in values.items():
        set_key(data, k, v)
    return validate(data, source=source, origin=origin)


def apply_overrides(scene: Scene, assignments: list[str]) -> Scene:
    """Apply ``KEY=VALUE`` strings (the CLI's --set) and re-validate."""
    values = {}
    for a in assignments:
        if "=" not in a:
            raise SceneError(f"--set {a!r}: expected KEY=VALUE")
        k, v = a.split("=", 1)
        values[k.strip()] = parse_value(v.strip())
    return scene.with_values(**values)
