#!/usr/bin/env bash
# Samples this VM's speed while it drifts between phases (docs/performance.md, tenth to
# twelfth sessions), and measures the issue targets whenever it is in its fast phase.
#
#   tools/phase_watch.sh [MINUTES] [OUTDIR]      (defaults: 60 minutes, ./out/phase)
#
# Every 3 minutes: a short `mcl bench` (N = 1e3 and 1e6, 1 and 2 threads, single precision,
# one round) appended to OUTDIR/samples.txt, one line per sample: the UTC time, then the JSON.
# When that sample's N = 1e6 on two threads is below FAST_NS (default 9 ns per particle-step),
# it also runs, at once:
#   - issue 9's command, `mcl bench --particles 1000,100000,1000000 --threads 1,2 --steps 40
#     --rounds 5 --precision single --json`, into OUTDIR/fast9.txt;
#   - issue 5's criterion entries, `resample/(copy-floor|systematic+gather-fused)/(1t|2t)/
#     (100000|1000000)`, the medians into OUTDIR/fast5.txt.
# With BASELINE_PY set (a Python with tools/baseline/requirements.txt installed), every sample
# is followed by the issues' baselines at N = 1e5, one line each in OUTDIR/baselines.txt: the
# UTC time, then the JSON of tools/baseline/numpy_step.py (filterpy's resample + gather, the
# NumPy + filterpy step) and of examples/scalar_step.rs (the plain scalar Rust step), so that
# the baselines and mcl are measured in the same minutes.
# With PROBE set (a binary built from tools/cpu_probe.c), every sample is also preceded by the
# probe's two rates (the clock, the FMA throughput), one line each in OUTDIR/probe.txt.
# Anything else running on the VM skews the samples; run it alone. Build first:
#   cargo build --release --example scalar_step && cargo build --release &&
#   cargo bench -p mcl-resample --bench resample --no-run
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

minutes=${1:-60}
out=${2:-out/phase}
fast_ns=${FAST_NS:-9}
mkdir -p "$out"
mcl=target/release/mcl
[ -x "$mcl" ] || { echo "phase_watch: $mcl not built (cargo build --release)" >&2; exit 2; }

end=$(( $(date +%s) + 60 * minutes ))
while [ "$(date +%s)" -lt "$end" ]; do
    ts=$(date -u +%H:%M:%S)
    if [ -n "${PROBE:-}" ]; then
        echo "$ts $("$PROBE" | head -2 | paste -sd' ')" >> "$out/probe.txt"
    fi
    sample=$("$mcl" bench --particles 1000,1000000 --threads 1,2 --steps 20 --rounds 1 \
        --precision single --json)
    echo "$ts $sample" >> "$out/samples.txt"
    if [ -n "${BASELINE_PY:-}" ]; then
        echo "$(date -u +%H:%M:%S) $("$BASELINE_PY" tools/baseline/numpy_step.py \
            --particles 100000 --steps 3 --repeats 1) $(target/release/examples/scalar_step \
            100000 5)" >> "$out/baselines.txt"
    fi
    ns=$(python3 -c 'import json,sys; d=json.load(sys.stdin); print(next(r["ns_per_particle_step"] for r in d["runs"] if r["particles"]==1000000 and r["threads"]==2))' <<< "$sample")
    if python3 -c "import sys; sys.exit(0 if $ns < $fast_ns else 1)"; then
        echo "$(date -u +%H:%M:%S) $("$mcl" bench --particles 1000,100000,1000000 --threads 1,2 \
            --steps 40 --rounds 5 --precision single --json)" >> "$out/fast9.txt"
        medians=$(cargo bench -q -p mcl-resample --bench resample -- --warm-up-time 1 \
            --measurement-time 3 --noplot \
            'resample/(copy-floor|systematic\+gather-fused)/(1t|2t)/(100000|1000000)$' 2>&1 |
            grep -E '^resample/|time:' | grep -v '%' | paste - - |
            awk '{print $1, $5 $6}' | paste -sd' ')
        echo "$(date -u +%H:%M:%S) $medians" >> "$out/fast5.txt"
    fi
    sleep 180
done
