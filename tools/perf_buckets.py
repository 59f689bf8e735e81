#!/usr/bin/env python3
"""Where a `perf record` profile's samples fall: per function of one binary, and per source line.

    perf record -e cpu-clock -F 5000 -o perf.data target/release/mcl bench ...
    python3 tools/perf_buckets.py target/release/mcl perf.data [--top 15] [--lines 6]

Prints the share of all samples in each function of the binary (functions with the same name,
such as the many `mcl_math::simd::run_avx2` that `dispatch` instantiates, are told apart by
their start address), then, with `--lines N`, for each of the top functions the N source lines
(innermost inlined frame, from `addr2line`) that hold most of its samples.

Why not `perf report --sort sym -v`: it names every `run_avx2` alike. Why not the raw sample
address with `addr2line`: perf's sample addresses are run-time addresses, and mapping them back
through the mapping's file offset alone misses the executable segment's offset between file and
virtual addresses (0x1000 in this project's binaries), which lands every sample in the wrong
function. This tool reads that offset from `readelf -lW`.
"""

import argparse
import bisect
import collections
import re
import subprocess
import sys


def segments(binary):
    """(file offset, virtual address, file size) of each LOAD segment."""
    out = subprocess.run(["readelf", "-lW", binary], capture_output=True, text=True, check=True)
    segs = []
    for line in out.stdout.splitlines():
        p = line.split()
        if p and p[0] == "LOAD":
            segs.append((int(p[1], 16), int(p[2], 16), int(p[4], 16)))
    return segs


def functions(binary):
    """Sorted (start, size, name) of the binary's defined functions."""
    out = subprocess.run(
        ["nm", "--defined-only", "-S", binary], capture_output=True, text=True, check=True
    )
    syms = []
    for line in out.stdout.splitlines():
        p = line.split()
        if len(p) == 4 and p[2] in "tTwW":
            syms.append((int(p[0], 16), int(p[1], 16), p[3]))
    syms.sort()
    return syms


def samples(binary, data):
    """The virtual addresses (in the binary) of the samples in it, and the total sample count."""
    name = binary.rsplit("/", 1)[-1]
    segs = segments(binary)
    out = subprocess.run(
        ["perf", "script", "-i", data, "--show-mmap-events", "-F", "ip,dso"],
        capture_output=True,
        text=True,
        check=True,
    )
    maps = []  # (run-time start, run-time end, virtual address of start)
    addrs, total = [], 0
    for line in out.stdout.splitlines():
        if "PERF_RECORD_MMAP" in line:
            if name in line and "r-xp" in line:
                m = re.search(r"\[0x([0-9a-f]+)\(0x([0-9a-f]+)\) @ 0x([0-9a-f]+)", line)
                start, length, pgoff = (int(g, 16) for g in m.groups())
                # The segment the mapping starts in: its file offset rounded down to a page
                # (mappings start on pages, segments need not).
                inside = [s for s in segs if s[0] & ~0xFFF <= pgoff < s[0] + max(s[2], 1)]
                seg = max(inside, default=(pgoff, pgoff, 0))
                maps.append((start, start + length, pgoff - seg[0] + seg[1]))
            continue
        p = line.split()
        if not p:
            continue
        total += 1
        if name not in line:
            continue
        ip = int(p[0], 16)
        for start, end, vaddr in maps:
            if start <= ip < end:
                addrs.append(ip - start + vaddr)
                break
    return addrs, total


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("binary")
    ap.add_argument("data")
    ap.add_argument("--top", type=int, default=15, help="functions to list")
    ap.add_argument("--lines", type=int, default=0, help="source lines per listed function")
    args = ap.parse_args()
    syms = functions(args.binary)
    starts = [s[0] for s in syms]
    addrs, total = samples(args.binary, args.data)
    if total == 0:
        sys.exit("no samples")
    per_fn = collections.Counter()
    per_addr = collections.defaultdict(collections.Counter)
    for a in addrs:
        i = bisect.bisect_right(starts, a) - 1
        key = (syms[i][0], syms[i][2]) if i >= 0 and a < syms[i][0] + syms[i][1] else (0, "?")
        per_fn[key] += 1
        per_addr[key][a] += 1
    print(f"{total} samples, {100 * len(addrs) / total:.1f} % in {args.binary}")
    for key, n in per_fn.most_common(args.top):
        demangled = subprocess.run(
            ["c++filt"], input=key[1], capture_output=True, text=True
        ).stdout.strip()
        print(f"{100 * n / total:6.2f} %  {key[0]:#x}  {demangled[:90]}")
        if args.lines and key[0]:
            hot = per_addr[key]
            where = subprocess.run(
                ["addr2line", "-e", args.binary] + [hex(a) for a in hot],
                capture_output=True,
                text=True,
            ).stdout.splitlines()
            lines = collections.Counter()
            for a, loc in zip(hot, where):
                lines["/".join(loc.split("/")[-3:])] += hot[a]
            for loc, m in lines.most_common(args.lines):
                print(f"            {100 * m / n:5.1f} % of it  {loc}")


if __name__ == "__main__":
    main()
