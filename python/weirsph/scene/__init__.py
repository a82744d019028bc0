"""Scenes: a TOML file (or the same content as Python objects), validated once.

- :mod:`.schema`: the keys, their types, defaults, units and checks; the two depths
  (``depth`` sets dx, :func:`reference_depth` scales t*, ``c0 = "auto"`` and the repulsion);
- :mod:`.geometry`: walls and plates behind the :class:`Solid` interface, fluid blocks, and
  where a thin wall's dummy layers continue (:func:`backing`);
- :mod:`.validate`: :func:`validate` and the validated :class:`Scene`;
- :mod:`.overrides`: dotted key paths and ``--set`` values; :mod:`.load`: built-in scenes and
  files; :mod:`.toml`: the TOML writer.

:mod:`weirsph.compile` turns a valid scene into particles and the effects that run.
"""

from .geometry import Rect, RectSolid, Solid, backing, plate_rect, solids_of
from .load import apply_overrides, builtin_scenes, load_scene
from .overrides import parse_value, set_key
from .schema import (DOMAIN, EFFECTS, FIGURES, FLUID, INFLOW, INTEGRATORS, OUTFLOW, PLATE, PROBE, RESERVED_SERIES,
                     SINK, STABILITY, STEADY, TOP, WALL, WEIR, Integrator, Key, SceneError, nappe_h0, reference_depth,
                     required_c0, table_max, table_value)
from .toml import dumps_toml
from .validate import Scene, validate

__all__ = ["Scene", "SceneError", "INTEGRATORS", "load_scene", "validate", "builtin_scenes", "apply_overrides",
           "parse_value"]
