"""Benchmark states that are not a lattice: checkpoints of real flows to time steps from
(``benchmarks/throughput.py --state DIR/checkpoint.h5``).

    python benchmarks/make_states.py --out states                   # every case
    python benchmarks/make_states.py --out states --cases weir40 dambreak

Each case runs a built-in scene to the time named below and keeps its checkpoint there
(``DIR/<case>/checkpoint.h5``, beside the run's few frames):

  weir40    sharp_crested_weir at H/dx = 40 to t = 1.0 s: the Rehbock start has become a
            nappe, the jet has formed and falls into the downstream reach, the buffers work
  weir80    the same at H/dx = 80 (the paper's resolution)
  weir80_steady  the same to t = 4.6 s, near its steady state (the store scrambled by the
            flow; the state of benchmarks/README.md's `runs/w80b`, an earlier run's checkpoint
            at t = 4.58 s)
  dambreak  dam_break (H/dx = 30) to t = 0.6 s: the front has struck the far wall and runs up
            it, the water is splashing

The states are made where they are used, not shipped: a checkpoint holds the scene it was
made from and is read only by the version of weirsph that wrote it.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

CASES = {
    "weir40": ("sharp_crested_weir", {"resolution": 40, "t_end": 1.0, "output_interval": 0.5}),
    "weir80": ("sharp_crested_weir", {"resolution": 80, "t_end": 1.0, "output_interval": 0.5}),
    "weir80_steady": ("sharp_crested_weir", {"resolution": 80, "t_end": 4.6, "output_interval": 0.5}),
    "dambreak": ("dam_break", {"resolution": 30, "t_end": 0.6, "output_interval": 0.3}),
}


def make(case: str, out: Path, threads: int | None) -> Path:
    import weirsph

    name, values = CASES[case]
    scene = weirsph.load_scene(name, **values)
    t0 = time.perf_counter()
    # a checkpoint interval longer than the run: the checkpoint is written at its end only
    weirsph.run(scene, out / case, threads=threads, checkpoint_every=1e9, overwrite=True, quiet=True)
    path = out / case / "checkpoint.h5"
    print(f"{case}: {name} {values} -> {path} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    for c in a.cases:
        make(c, a.out, a.threads)


if __name__ == "__main__":
    main()
