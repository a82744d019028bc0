"""The cost of the walls' pressure treatments per step, paired: the modified dynamic boundary
condition (``effects.mdbc``) and the centripetal wall pressure (``effects.wall_curvature``).

    OMP_NUM_THREADS=1 python benchmarks/wall_pressure_cost.py --scene ogee_spillway --resolution 20 --steps 40 --rounds 7

Builds the scene three times (the default wall pressure, ``mdbc``, ``wall_curvature``), steps
each by the same number of steps in turn, round after round (so that the machine's drift falls
on all alike), and prints the median time of a step of each and its ratio to the default's. The
states drift apart (the walls' pressures change the flow), so the step and particle counts are
the same but not the particles' paths.
"""

from __future__ import annotations

import argparse

from paired import effect_variants_table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="ogee_spillway")
    ap.add_argument("--resolution", type=float, default=20)
    ap.add_argument("--steps", type=int, default=40, help="steps of each variant per round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=10, help="steps of each variant before timing")
    ap.add_argument("--state", metavar="CHECKPOINT",
                    help="start every variant from this checkpoint's state (make_states.py), not the scene's start")
    a = ap.parse_args()
    variants = {"default": {}, "mdbc": {"mdbc": True}, "wall_curvature": {"wall_curvature": True}}
    print(effect_variants_table(a.scene, a.resolution, variants, a.steps, a.rounds, a.warmup, "wall pressure",
                                state=a.state))


if __name__ == "__main__":
    main()
