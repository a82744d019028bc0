"""Write weirsph/_target.py: the instruction sets the Fortran core is built for.

Run by meson at configure time with the Fortran compiler's command and the -march flag of
the build (option cpu).  ``gfortran -Q --help=target`` lists the target's options; the ones
that let the compiler emit instructions a CPU may lack are kept, under their names in
/proc/cpuinfo, so that ``weirsph.core`` can refuse a core built for instructions the CPU
running it does not have (instead of the CPU's illegal-instruction fault).
"""

import subprocess
import sys

#: gcc's -m option -> the flag of /proc/cpuinfo: the instruction sets a compiler emits in
#: numerical code
CPUINFO_NAME = {
    "sse3": "pni", "ssse3": "ssse3", "sse4.1": "sse4_1", "sse4.2": "sse4_2", "sse4a": "sse4a",
    "popcnt": "popcnt", "lzcnt": "abm", "movbe": "movbe", "bmi": "bmi1", "bmi2": "bmi2",
    "avx": "avx", "avx2": "avx2", "fma": "fma", "fma4": "fma4", "f16c": "f16c",
    "avx512f": "avx512f", "avx512cd": "avx512cd", "avx512dq": "avx512dq", "avx512bw": "avx512bw",
    "avx512vl": "avx512vl", "avx512ifma": "avx512ifma", "avx512vbmi": "avx512vbmi",
    "avx512vbmi2": "avx512_vbmi2", "avx512vnni": "avx512_vnni", "avx512bitalg": "avx512_bitalg",
    "avx512vpopcntdq": "avx512_vpopcntdq", "avx512bf16": "avx512_bf16", "avx512fp16": "avx512_fp16",
    "avxvnni": "avx_vnni",
}


def main(argv):
    compiler, march = argv[:-1], argv[-1]
    arch, enabled = "", []
    try:
        out = subprocess.run([*compiler, *([march] if march else []), "-Q", "--help=target"],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        out = ""
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0] == "-march=":
            arch = parts[1]
        elif len(parts) == 2 and parts[1] == "[enabled]" and parts[0].startswith("-m"):
            name = parts[0][2:]
            if name in CPUINFO_NAME:
                enabled.append(CPUINFO_NAME[name])
    option = march[len("-march="):] if march.startswith("-march=") else ""
    target = option if option in ("", arch) else f"{option} ({arch})" if arch else option
    print('"""The instruction sets the Fortran core was built for (written by fortran/target_features.py)."""')
    print(f"CPU_OPTION = {option!r}  #: meson option cpu of the build")
    print(f"TARGET = {(target or arch or 'the compiler default')!r}  #: as the compiler resolved -march")
    print(f"FEATURES = {tuple(sorted(set(enabled)))!r}  #: /proc/cpuinfo flags the core may use")


if __name__ == "__main__":
    main(sys.argv[1:])
