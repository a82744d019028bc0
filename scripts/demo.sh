#!/usr/bin/env bash
# Install (scripts/setup.sh), run the default scene `hydrostatic_tank` with and without the
# hydrostatic correction to t* = 100, and draw its figures into runs/hydrostatic_tank/; then
# the main job, the sharp-crested weir, at a coarse H/dx = 20 to its steady state (mass
# balance), ending with its answer (head, Cd against Rehbock), with its nappes against Lodomez
# into runs/sharp_crested_weir/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export PATH="$PWD/.venv/bin:$PATH"
weirsph run hydrostatic_tank --out runs/hydrostatic_tank --overwrite
# Without the correction (Ferrari's original diffusion) the tank swells spuriously; the
# instability detector would stop it at t* = 25 (2 % energy growth), so its energy check is
# switched off here to show the swelling over the whole run.
weirsph run hydrostatic_tank --out runs/hydrostatic_tank_uncorrected --overwrite --set hydrostatic_correction=false \
        --set stability.max_energy_growth=0
weirsph plot runs/hydrostatic_tank/run.h5 runs/hydrostatic_tank_uncorrected/run.h5 --out runs/hydrostatic_tank
ls runs/hydrostatic_tank/*.png
weirsph run sharp_crested_weir --out runs/sharp_crested_weir --overwrite --set resolution=20
weirsph plot runs/sharp_crested_weir/run.h5 --out runs/sharp_crested_weir
weirsph analyse runs/sharp_crested_weir   # its answer again: steady or not, q, head, Cd (results.json)
ls runs/sharp_crested_weir/*.png
