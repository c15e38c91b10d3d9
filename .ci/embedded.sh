#!/usr/bin/env bash
# Embedding proof (issue #7): the kernel's replica-exchange renderer as
# bare-metal Cortex-M4F firmware (embedded/), built with no allocator, run
# under QEMU (netduinoplus2, an STM32F405), and compared with the host build
# of the same render. Exits non-zero on any build failure, any allocator
# symbol, a QEMU failure or timeout, or any difference between the images
# (they are bit-identical: the comparison's tolerance is 0).
set -euo pipefail
cd "$(dirname "$0")/../embedded"

step() { printf '\n=== %s (%ss)\n' "$*" "$SECONDS"; }

TARGET=thumbv7em-none-eabihf
FIRMWARE=target/$TARGET/release/tempera-embedded
HOST=target/release/tempera-embedded
OUT=target/ci
mkdir -p "$OUT"

step "toolchain and QEMU"
rustup target add "$TARGET"
if ! command -v qemu-system-arm >/dev/null; then
    apt-get update
    apt-get install -y qemu-system-arm
fi
qemu-system-arm --version | head -1

# Symbol and size tools: LLVM's if present, else GNU binutils (both read
# ARM ELF files).
pick() { for t in "$@"; do command -v "$t" >/dev/null && { echo "$t"; return; }; done; echo "none"; }
NM=$(pick llvm-nm rust-nm arm-none-eabi-nm nm)
SIZE=$(pick llvm-size rust-size arm-none-eabi-size size)

step "firmware build ($TARGET, release)"
cargo build --locked --release --target "$TARGET"

step "no allocator in the firmware ($NM)"
if [ "$NM" = none ]; then
    echo "no nm tool found" >&2
    exit 1
fi
"$NM" -C "$FIRMWARE" >"$OUT/firmware.nm"
# A vacuous check on a stripped binary would pass: require the symbols the
# firmware must have.
for sym in Reset __cortex_m_rt_main tempera_kernel; do
    grep -q "$sym" "$OUT/firmware.nm" || { echo "symbol $sym missing: is the binary stripped?" >&2; exit 1; }
done
if grep -E -i '__rust_alloc|__rust_dealloc|__rust_realloc|__rg_|__rdl_|alloc_error|no_alloc_shim|(^|[ :<])alloc::' "$OUT/firmware.nm"; then
    echo "allocator symbols in the firmware" >&2
    exit 1
fi
echo "$(wc -l <"$OUT/firmware.nm") symbols, none from an allocator or the alloc crate"
if command -v llvm-dwarfdump >/dev/null; then
    # The debug line tables name every source file compiled in: only core
    # and compiler_builtins from the standard library, never alloc or std.
    if llvm-dwarfdump --debug-line "$FIRMWARE" | grep -E -o 'library/(alloc|std)/[^"]*' | sort -u | grep .; then
        echo "alloc or std source in the firmware" >&2
        exit 1
    fi
    echo "debug info: no source file of alloc or std"
fi

step "firmware size ($SIZE)"
"$SIZE" "$FIRMWARE"
"$SIZE" -A "$FIRMWARE" | grep -E '^(section|\.vector_table|\.text|\.rodata|\.data|\.bss|\.uninit) '

step "firmware under QEMU (netduinoplus2, Cortex-M4F, semihosting)"
rc=0
timeout 120 qemu-system-arm -machine netduinoplus2 -nographic \
    -semihosting-config enable=on,target=native \
    -kernel "$FIRMWARE" >"$OUT/qemu.txt" 2>"$OUT/qemu.err" || rc=$?
cat "$OUT/qemu.err"
if [ "$rc" -ne 0 ]; then
    echo "QEMU run failed (exit $rc; 124 = timeout)" >&2
    exit 1
fi

step "host build and the same render"
cargo build --locked --release
"$HOST" >"$OUT/host.txt"

step "compare (tolerance 0: bit-identical)"
"$HOST" compare "$OUT/host.txt" "$OUT/qemu.txt"
"$HOST" pfm "$OUT/qemu.txt" "$OUT/qemu.pfm"
echo "image: embedded/$OUT/qemu.pfm"

step "done"
