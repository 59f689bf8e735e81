#!/usr/bin/env python3
"""Static cycle counts of a binary's hot loops with llvm-mca (docs/performance.md, ninth session).

Finds every loop of BINARY (a conditional backward branch no further back than --max-bytes) whose
instructions match all the regular expressions of PATTERNS (comma-separated, e.g.
'vdivps.*zmm,vsqrtps.*zmm' for the single-precision pair loop), writes its instructions without
the branches to /tmp/loop_<binary>_<address>.s, and prints llvm-mca's cycles per iteration,
IPC and block reciprocal throughput for MCPU.

    python3 tools/mca_loops.py target/release/mcl 'vdivps.*zmm,vsqrtps.*zmm' icelake-server

The VM's speed drifts too much for criterion to resolve a few percent (docs/performance.md);
this count does not drift. It is a model: a loop whose extracted text holds cold blocks or calls
(llvm-mca assumes 100 cycles for a call) is overestimated; compare builds of the same loop only.
Needs objdump and llvm-mca (Debian: binutils, llvm-14).
"""

import argparse
import os
import re
import subprocess


def loops(binary, patterns, max_bytes):
    """(start address, instruction texts) of each matching loop."""
    dump = subprocess.run(
        ["objdump", "-d", "--no-show-raw-insn", "-M", "att", binary],
        capture_output=True, text=True, check=True,
    ).stdout
    lines = []
    for line in dump.splitlines():
        m = re.match(r"\s+([0-9a-f]+):\s+(.*)", line)
        if m:
            lines.append((int(m.group(1), 16), m.group(2).split("#")[0].strip()))
    index = {a: i for i, (a, _) in enumerate(lines)}
    for i, (addr, ins) in enumerate(lines):
        m = re.match(r"(j[a-z]+)\s+([0-9a-f]+)", ins)
        if not m or m.group(1) == "jmp":
            continue
        target = int(m.group(2), 16)
        if target < addr and target in index and addr - target < max_bytes:
            body = [x for _, x in lines[index[target]:i + 1]]
            text = "\n".join(body)
            if all(re.search(p, text) for p in patterns):
                yield target, body


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("binary")
    ap.add_argument("patterns", help="comma-separated regular expressions the loop must match")
    ap.add_argument("mcpu", nargs="?", default="icelake-server")
    ap.add_argument("--max-bytes", type=int, default=3000)
    ap.add_argument("--iterations", type=int, default=200)
    ap.add_argument("--mca", default="llvm-mca-14")
    args = ap.parse_args()
    for start, body in loops(args.binary, args.patterns.split(","), args.max_bytes):
        path = "/tmp/loop_%s_%x.s" % (os.path.basename(args.binary), start)
        with open(path, "w") as f:
            f.writelines(x + "\n" for x in body if not re.match(r"j[a-z]+\s", x))
        out = subprocess.run(
            [args.mca, "-mcpu=" + args.mcpu, "-iterations=%d" % args.iterations, path],
            capture_output=True, text=True,
        )
        s = out.stdout + out.stderr
        total = re.search(r"Total Cycles:\s+(\d+)", s)
        ipc = re.search(r"IPC:\s+([\d.]+)", s)
        rt = re.search(r"Block RThroughput:\s+([\d.]+)", s)
        if not total:
            print("%x: llvm-mca failed: %s" % (start, s[:300]))
            continue
        print("%x n=%d cycles/iter=%.1f IPC=%s RThroughput=%s (%s)" % (
            start, len(body), int(total.group(1)) / args.iterations,
            ipc.group(1) if ipc else "?", rt.group(1) if rt else "?", path))


if __name__ == "__main__":
    main()
