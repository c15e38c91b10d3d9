#!/usr/bin/env bash
# Fuzz step (issue #5): runs every cargo-fuzz target in fuzz/ for a short,
# fixed time from its committed seed corpus (fuzz/corpus/<target>/seed-*)
# and fails on any crash (a panic, an invariant violated, a sanitizer
# report, a timeout or an out-of-memory). Installs cargo-fuzz and a nightly
# toolchain when missing. About 6 minutes on 2 cores from a cold build
# (builds ≈ 3 min, then FUZZ_SECONDS per target).
#
#   FUZZ_SECONDS=600 bash .ci/fuzz.sh     # longer runs
#   bash .ci/fuzz.sh brdf sampler         # some targets only
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s (%ss)\n' "$*" "$SECONDS"; }

SECONDS_PER_TARGET=${FUZZ_SECONDS:-45}
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
    TARGETS=(brdf sampler detailed_balance scene_file)
fi

step "nightly toolchain and cargo-fuzz"
if ! rustup run nightly rustc --version >/dev/null 2>&1; then
    rustup toolchain install nightly --profile minimal
fi
rustup run nightly rustc --version
if ! command -v cargo-fuzz >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi
cargo fuzz --version

step "build all fuzz targets (sanitizer: address, debug assertions on)"
cargo +nightly fuzz build

failed=()
for t in "${TARGETS[@]}"; do
    step "fuzz $t for ${SECONDS_PER_TARGET}s"
    corpus=fuzz/corpus/$t
    mkdir -p "$corpus"
    # Work on a copy so the committed seeds are never rewritten; findings
    # (crash-*, timeout-*, oom-*) go to fuzz/artifacts/$t/.
    work=$(mktemp -d)
    cp "$corpus"/seed-* "$work"/ 2>/dev/null || true
    log=$(mktemp)
    set +e
    cargo +nightly fuzz run "$t" "$work" -- \
        -max_total_time="$SECONDS_PER_TARGET" -timeout=20 -print_final_stats=1 \
        >"$log" 2>&1
    status=$?
    set -e
    rm -rf "$work"
    grep -E '^#[0-9]+ +DONE|^Done [0-9]+ runs|^stat::number_of_executed_units|^stat::peak_rss_mb' "$log" || true
    if [ "$status" -ne 0 ]; then
        echo "fuzz target $t FAILED (exit $status):"
        grep -E -A8 'panicked at|ERROR: libFuzzer|ERROR: AddressSanitizer|SUMMARY' "$log" | head -n 80 || true
        tail -n 30 "$log"
        echo "artifacts:"
        ls -l "fuzz/artifacts/$t" 2>/dev/null || true
        for a in fuzz/artifacts/"$t"/*; do
            [ -f "$a" ] || continue
            echo "--- $a (reproduce: cargo +nightly fuzz run $t $a)"
            cargo +nightly fuzz fmt "$t" "$a" 2>&1 | tail -n 60 || true
        done
        failed+=("$t")
    fi
    rm -f "$log"
done

step "done"
if [ ${#failed[@]} -ne 0 ]; then
    echo "fuzz targets with findings: ${failed[*]}"
    exit 1
fi
echo "all fuzz targets ran without a finding: ${TARGETS[*]}"
