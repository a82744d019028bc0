"""Cost of the XDMF index update per frame (issue 13: run.xdmf was rewritten whole after
every frame, a cost that grew with the number of frames).

For each frame count N a RunWriter writes N frames of a small store (the hydrostatic tank at
resolution 10: 200 water particles, 472 in all) into a fresh directory in a temporary
folder, as a run does (frame to run.h5, flush, index update). Timed, wall clock:

  new, mean         the index update (one in-place write of the new grid and the closing
                    tail) per frame, mean over the N frames
  new, last 100     the same over the last 100 frames (flat in N: the cost does not grow)
  old, at frame N   one whole rewrite of the index of N frames (write to run.xdmf.tmp,
                    rename), which the old method paid after every frame: median of 5
                    (today's grids, with the velocity, about 20 % longer than the old ones)
  old, mean         that cost averaged over a run of N frames, from whole rewrites timed at
                    10 frame counts between 1 and N (the cost is linear in the frame count)
  write_frame       the whole frame write per frame (run.h5 and index), mean over the last
                    100 frames, for scale.  It grows with N too, in HDF5: the run file keeps
                    its metadata cache from evicting (weirsph.io.output's
                    _metadata_to_disk_on_flush_only, for crash safety), and a flush takes
                    longer the more frames the cache holds (here 0.07 ms a flush over the
                    first 100 frames, 2.3 ms at 3,000; with evictions on, 0.6 ms at 3,000)

    python benchmarks/xdmf_cost.py                  # N = 100 1000 5000, about 45 s
    python benchmarks/xdmf_cost.py --frames 100 1000 5000 --dir /tmp

The index and run.h5 go to a temporary folder (--dir to choose where: the file system
matters).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or "unknown CPU"


def whole_rewrite_seconds(writer, n_frames: int, repeats: int = 5) -> float:
    """Median time of the old per-frame update: the whole index of the first ``n_frames``."""
    frames = writer.frames
    writer.frames = frames[:n_frames]
    try:
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            writer._write_xdmf()
            times.append(time.perf_counter() - t0)
    finally:
        writer.frames = frames
    return statistics.median(times)


def measure(n_frames: int, root: Path) -> dict:
    import weirsph
    from weirsph.compile import compile_scene
    from weirsph.io.output import RunWriter

    compiled = compile_scene(weirsph.load_scene("hydrostatic_tank", resolution=10))
    store = compiled.store
    with tempfile.TemporaryDirectory(dir=root) as tmp:
        writer = RunWriter(tmp, compiled, ["time"])
        append = writer._append_xdmf
        index_times = []

        def timed_append():
            t0 = time.perf_counter()
            append()
            index_times.append(time.perf_counter() - t0)

        writer._append_xdmf = timed_append
        frame_times = []
        for k in range(n_frames):
            t0 = time.perf_counter()
            writer.write_frame(0.01 * k, k, store)
            frame_times.append(time.perf_counter() - t0)
        size = writer.xdmf_path.stat().st_size
        old_at_n = whole_rewrite_seconds(writer, n_frames)
        ks = sorted({max(1, round(n_frames * (j + 0.5) / 10)) for j in range(10)})
        old_mean = statistics.fmean(whole_rewrite_seconds(writer, k, repeats=3) for k in ks)
        writer._write_xdmf()  # leave the index whole, as a run would
        writer.file.close()
    return {
        "N": n_frames,
        "particles": store.n,
        "index_bytes": size,
        "new_mean_us": 1e6 * statistics.fmean(index_times),
        "new_last100_us": 1e6 * statistics.fmean(index_times[-100:]),
        "old_at_N_us": 1e6 * old_at_n,
        "old_mean_us": 1e6 * old_mean,
        "write_frame_us": 1e6 * statistics.fmean(frame_times[-100:]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, nargs="+", default=[100, 1000, 5000])
    ap.add_argument("--dir", type=Path, default=None, help="where the temporary run files go")
    args = ap.parse_args()
    print(f"CPU: {cpu_model()}; files in {args.dir or tempfile.gettempdir()}")
    rows = [measure(n, args.dir) for n in args.frames]
    print(f"{rows[0]['particles']} particles a frame; times per frame in microseconds\n")
    print("| frames N | index size | new, mean | new, last 100 | old, at frame N | old, mean | write_frame |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['N']:,} | {r['index_bytes'] / 1e6:.2f} MB | {r['new_mean_us']:.0f} | {r['new_last100_us']:.0f} "
              f"| {r['old_at_N_us']:,.0f} | {r['old_mean_us']:,.0f} | {r['write_frame_us']:,.0f} |")


if __name__ == "__main__":
    main()
