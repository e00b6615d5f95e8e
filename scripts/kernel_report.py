#!/usr/bin/env python3
"""Tables of what ptxas made of each kernel (scripts/kernel-report.sh runs this).

usage: kernel_report.py NEW.ptxas [OLD.ptxas] [--sass NEW.sass [OLD.sass]]

The .ptxas files are `ptxas -v` logs; the .sass files `cuobjdump -sass` listings. Prints
registers, stack frame and spills per kernel (with OLD: both, and a mark where they
differ), then for the SASS listings the instruction mix per kernel: the counts that
betray a slow kernel without a GPU (local memory, atomics, shuffles, global traffic).
"""
import re
import sys
from collections import Counter, OrderedDict


def ptxas_table(path):
    """kernel -> (registers, stack bytes, spill store bytes, spill load bytes), entry
    points only (a device function that was not inlined is part of its callers)."""
    out, cur = {}, None
    text = open(path).read()
    entries = set(re.findall(r"Compiling entry function '(\w+)'", text))
    for line in text.splitlines():
        m = re.search(r"Function properties for (\w+)", line)
        if m:
            cur = m.group(1) if m.group(1) in entries else None
            continue
        m = re.search(r"(\d+) bytes stack frame, (\d+) bytes spill stores, (\d+) bytes spill loads", line)
        if m and cur:
            stack, st, ld = map(int, m.groups())
            out[cur] = [None, stack, st, ld]
            continue
        m = re.search(r"Used (\d+) registers", line)
        if m and cur in out:
            out[cur][0] = int(m.group(1))
    return dict(sorted(out.items()))


# SASS opcode (before the first '.') -> column of the mix.
CLASSES = OrderedDict(
    [
        ("local ld/st", ("LDL", "STL")),
        ("atomics", ("ATOM", "ATOMG", "RED", "ATOMS")),
        ("warp redux", ("REDUX",)),
        ("shuffles", ("SHFL",)),
        ("global ld", ("LDG",)),
        ("global st", ("STG",)),
        ("shared ld/st", ("LDS", "STS")),
        ("barriers", ("BAR",)),
    ]
)


def sass_mix(path):
    """kernel -> Counter of CLASSES plus 'instructions'."""
    out, cur = OrderedDict(), None
    for line in open(path):
        m = re.match(r"\s+Function : (\w+)", line)
        if m:
            cur = m.group(1)
            out[cur] = Counter()
            continue
        m = re.match(r"\s+/\*[0-9a-f]{4,}\*/\s+(?:@!?U?P\w+\s+)?([A-Z0-9_]+)", line)
        if not (m and cur):
            continue
        op = m.group(1)
        if op == "NOP":
            continue
        out[cur]["instructions"] += 1
        for col, ops in CLASSES.items():
            if op in ops:
                out[cur][col] += 1
    return out


def fmt(v):
    return "-" if v is None else str(v)


def print_ptxas(new, old):
    head = ["kernel", "registers", "stack B", "spill st B", "spill ld B"]
    print("| " + " | ".join(head) + " |" + (" changed |" if old else ""))
    print("|" + "---|" * (len(head) + (1 if old else 0)))
    for k, v in new.items():
        if old is None:
            print(f"| {k} | " + " | ".join(fmt(x) for x in v) + " |")
            continue
        o = old.get(k)
        cells = [fmt(x) if o is None or o[i] == x else f"{fmt(o[i])} -> {fmt(x)}" for i, x in enumerate(v)]
        print(f"| {k} | " + " | ".join(cells) + f" | {'new kernel' if o is None else ('yes' if o != v else '')} |")
    for k in old or {}:
        if k not in new:
            print(f"| {k} | (gone) | | | | yes |")


def print_sass(new, old):
    cols = ["instructions"] + list(CLASSES)
    print("| kernel | " + " | ".join(cols) + " |")
    print("|" + "---|" * (len(cols) + 1))
    for k, c in new.items():
        o = (old or {}).get(k)
        cells = [str(c[x]) if o is None or o[x] == c[x] else f"{o[x]} -> {c[x]}" for x in cols]
        print(f"| {k} | " + " | ".join(cells) + " |")


def main(argv):
    sass = []
    if "--sass" in argv:
        i = argv.index("--sass")
        argv, sass = argv[:i], argv[i + 1 :]
    if not 1 <= len(argv) <= 2 or len(sass) > 2:
        sys.exit(__doc__)
    tables = [ptxas_table(p) for p in argv]
    print_ptxas(tables[0], tables[1] if len(tables) > 1 else None)
    if sass:
        mixes = [sass_mix(p) for p in sass]
        print()
        print_sass(mixes[0], mixes[1] if len(mixes) > 1 else None)


if __name__ == "__main__":
    main(sys.argv[1:])
