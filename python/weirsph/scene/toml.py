"""Writing a scene table as TOML (the scene stored in every run file)."""

from __future__ import annotations

__all__ = ["dumps_toml"]


#: characters a TOML basic string writes escaped (TOML 1.0, "String")
_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _control(c: str) -> bool:
    """A control character, which a TOML basic string may hold only as an escape."""
    return ord(c) < 0x20 or ord(c) == 0x7F


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + "".join(_ESCAPES.get(c) or (f"\\u{ord(c):04x}" if _control(c) else c) for c in v) + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(a) for a in v) + "]"
    raise TypeError(v)


def dumps_toml(data: dict) -> str:
    """Minimal TOML writer for scene tables (scalars, arrays, tables, arrays of tables)."""
    lines, tables, arrays = [], [], []
    for k, v in data.items():
        if v is None:
            continue
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(a, dict) for a in v):
            arrays.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in tables:
        lines += ["", f"[{k}]"] + [f"{a} = {_toml_value(b)}" for a, b in v.items() if b is not None]
    for k, items in arrays:
        for item in items:
            lines += ["", f"[[{k}]]"] + [f"{a} = {_toml_value(b)}" for a, b in item.items() if b is not None]
    return "\n".join(lines) + "\n"
