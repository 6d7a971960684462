#!/usr/bin/env bash
# The controller tick through the C ABI from C beside the Rust cycle, in one run: the C program
# (bench/step_bench.c) and the same loop in Rust (benches/rust_cycle.rs), twice each,
# alternating, both reporting the median time per step over batches of 1000 steps of the same
# recorded closed loop; then criterion's controller_cycle for n = 2 (whose samples are tens of
# ms long, so its figures grow with the machine's load where the short-batch medians do not).
# Run from anywhere; prints the ratios last.
set -euo pipefail
cd "$(dirname "$0")/../../.."
target=${CARGO_TARGET_DIR:-target}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cargo build --release -p phri-c --quiet
cargo bench -p phri-c --bench rust_cycle --no-run --quiet 2>/dev/null
cc -std=c99 -D_POSIX_C_SOURCE=199309L -O2 -Icrates/phri-c/include crates/phri-c/bench/step_bench.c \
    "$target/release/libphri_c.a" -lm -lpthread -ldl -o "$out/step_bench"
for round in 1 2; do
    "$out/step_bench" | tee -a "$out/c.txt"
    cargo bench -p phri-c --bench rust_cycle --quiet 2>/dev/null | tee -a "$out/rust.txt"
done
if [ "${1:-}" != "--no-criterion" ]; then
    cargo bench -p phri-benches --bench core --quiet -- 'controller_cycle/step_(unchecked|validated)/2$' 2>&1 \
        | grep -E '^controller_cycle|time:' || true
fi
python3 - "$out/c.txt" "$out/rust.txt" <<'PY'
import re, statistics, sys
def medians(path, key):
    return [float(m.group(1)) for line in open(path) if key in line
            for m in [re.search(r"median ([\d.]+) ns", line)] if m]
c = statistics.median(medians(sys.argv[1], "C ABI"))
for name in ("step_unchecked", "step,"):
    r = statistics.median(medians(sys.argv[2], "Controller::" + name))
    print(f"C ABI {c:.1f} ns / Rust Controller::{name.rstrip(',')} {r:.1f} ns = {c / r:.2f}x")
PY
