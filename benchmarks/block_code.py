"""Counts of the neighbour blocks' machine code in a disassembly (objdump -d -l), for
benchmarks/block_code.sh: the instructions of the fluid rates (the symbols whose name holds
``fluid_rates``, its OpenMP body among them) that the line table attributes to pair_block
(fortran/neighbour_blocks.f90) or to the pair functions and the kernel exponential inlined
into it (continuity_pair and pressure_pair of pair_terms.f90, gauss_exp of kernel.f90).

    python benchmarks/block_code.py core.dis -march=znver1

Prints, for those instructions: all of them, the stack loads and stores (a memory operand on
%rsp or %rbp: spills, reloads, and the lanes' partial sums where they live on the stack),
the vector gathers, the masked loads (vmaskmovpd: slow on AMD's AVX2) and the scalar loads
that assemble a vector lane by lane (the kernel's table entries where no gather is emitted).
"""

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def pair_block_span():
    """The first and last line of pair_block in fortran/neighbour_blocks.f90."""
    lines = (ROOT / "fortran" / "neighbour_blocks.f90").read_text().splitlines()
    start = next(i for i, s in enumerate(lines, 1) if re.match(r"\s*pure subroutine pair_block\s*\(", s))
    end = next(i for i, s in enumerate(lines, 1) if i > start and re.match(r"\s*end subroutine pair_block", s))
    return start, end


def counts(dis_path):
    """{call site of pair_block: {count: n}} over the disassembly's fluid_rates symbols."""
    first, last = pair_block_span()
    in_rates = False
    header, chain, after_instruction = None, [], False
    sites = {}
    for line in Path(dis_path).read_text().splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:$", line)
        if m:
            in_rates = "fluid_rates" in m.group(1)
            header, chain = None, []
            continue
        if not in_rates:
            continue
        m = re.match(r"^inlined by (\S+):(\d+)", line)
        if m:
            if after_instruction:
                chain, after_instruction = [], False
            chain.append((Path(m.group(1)).name, int(m.group(2))))
            continue
        m = re.match(r"^(/\S+|\S+\.f90):(\d+)", line)
        if m:
            header, chain, after_instruction = (Path(m.group(1)).name, int(m.group(2))), [], False
            continue
        m = re.match(r"^\s+[0-9a-f]+:\s+(\S+)\s*(.*)$", line)
        if not m or header is None:
            continue
        after_instruction = True
        places = [header] + chain
        if not any(f == "neighbour_blocks.f90" and first <= ln <= last for f, ln in places):
            continue
        site = next((f"sweep.f90:{ln}" for f, ln in places if f == "sweep.f90"), "?")
        c = sites.setdefault(site, {"instructions": 0, "stack loads": 0, "stack stores": 0, "gathers": 0,
                                    "masked loads": 0, "lane loads": 0})
        op, args = m.group(1), m.group(2)
        c["instructions"] += 1
        operands = re.split(r",(?![^()]*\))", args)
        on_stack = [("(%rsp" in o or "(%rbp" in o) for o in operands]
        if any(on_stack) and not op.startswith("lea"):
            if on_stack[-1] and len(operands) > 1:
                c["stack stores"] += 1
            else:
                c["stack loads"] += 1
        if "gather" in op:
            c["gathers"] += 1
        if op.startswith(("vmaskmov", "vpmaskmov")) and not on_stack[-1]:
            c["masked loads"] += 1
        # one double loaded into a lane of a vector: a gather done by hand
        if op in ("vmovhpd", "vmovlpd", "vpinsrq") and "(" in args and not any(on_stack):
            c["lane loads"] += 1
    return sites


if __name__ == "__main__":
    label = sys.argv[2] if len(sys.argv) > 2 else ""
    for site, c in sorted(counts(sys.argv[1]).items()):
        print(f"{label:>20} block at {site}: " + ", ".join(f"{k} {v}" for k, v in c.items()))
