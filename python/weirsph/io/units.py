"""The units of a run's /series, from their names and the scene's probes: what run.h5 stores
with each series (its ``unit`` attribute) and what ``weirsph export`` writes in its units row."""

from __future__ import annotations

__all__ = ["series_unit", "KIND_CODES"]

#: the particle kinds of a frame's ``kind`` field (weirsph.particles), as run.h5 states them in
#: its ``kind_codes`` attribute
KIND_CODES = "0 fluid, 1 wall dummy, 2 wall dummy of the first layer (the repulsion's), 3 inflow buffer, " \
             "4 outflow buffer, 5 ghost dummy of a thin plate (seen only through the plate)"

#: the solver's and the effects' series
_FIXED = {
    "time": "s", "step": "-", "dt": "s", "E_pot": "J/m", "E_kin": "J/m", "max_drho": "-",
    "n_fluid": "-", "n_total": "-", "n_present": "-", "n_injected": "-", "n_deleted": "-",
    "inflow_depth": "m", "inflow_velocity": "m/s", "inflow_buffer_count": "-", "inflow_returned": "-",
    "outflow_buffer_count": "-", "outflow_depth": "m", "outflow_velocity": "m/s", "outflow_removed": "-",
    "jump_position": "m", "level": "m",
}
_QUANTITY = {"u": "m/s", "w": "m/s", "speed": "m/s", "p": "Pa", "rho": "kg/m^3"}
_PROBE = {"gauge": "m", "discharge": "m^2/s", "pool": "m"}


def series_unit(name: str, scene) -> str:
    """The unit of the series ``name`` of a run of ``scene`` ('-' for a count or a ratio, ''
    where it is not known): a gauge or pool level m, a discharge m^2/s, a nappe envelope
    Z = (z - z_crest)/h0 (-), a profile that of its quantity."""
    if name in _FIXED:
        return _FIXED[name]
    for p in scene["probe"]:
        if p["type"] in _PROBE and name == p["name"]:
            return _PROBE[p["type"]]
        if p["type"] == "nappe" and name in (p["name"] + "_upper", p["name"] + "_lower"):
            return "-"
        if p["type"] == "profile" and name == p["name"]:
            return _QUANTITY.get(str(p.get("quantity", "")), "")
    return ""
