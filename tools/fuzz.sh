#!/usr/bin/env bash
# Builds murk's libFuzzer targets (tests/fuzz; MURK_FUZZ=ON: clang 14, ASan +
# UBSan) and runs one of them. Needs clang-14 and libclang-rt-14-dev, which
# this script installs (the normal build and CI do not need them).
#   bash tools/fuzz.sh TARGET [SECONDS] [libFuzzer options...]
# A campaign as issue 14 asks (10^7 executions or 2 hours, in the background):
#   nohup bash tools/fuzz.sh TARGET 7200 -runs=10000000 > fuzzlogs/TARGET.log 2>&1 &
#   TARGET: scene | obj | vdb | exr
# Rates on the shared 2-core machine under load (session 6): OBJ ~2,000-7,000
# exec/s, scene ~1,200-1,900, EXR ~1,400 (EXR files only: PNG inputs are
# skipped under libFuzzer and replayed by CTest), VDB (structured grids)
# ~30, so 2 hours bounds its campaign. Two campaigns at a time is what the
# machine takes.
# The corpus grows in $BUILD/corpus/TARGET (seeded from tests/fuzz/corpus);
# crashing inputs land in $BUILD/artifacts/TARGET: fix the bug, then copy the
# input into tests/fuzz/regressions/TARGET so CTest (FuzzReplay.TARGET)
# replays it on every build.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${MURK_FUZZ_BUILD_DIR:-$ROOT/build-fuzz}"
TARGET="${1:?usage: fuzz.sh scene|obj|vdb|exr [SECONDS] [libFuzzer options]}"
SECONDS_TO_RUN="${2:-600}"
shift $(( $# >= 2 ? 2 : 1 ))

PKGS=(clang-14 libclang-rt-14-dev)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

if [[ "${MURK_FUZZ_DIRECT:-1}" == 1 ]]; then
  # Only the sources the target needs (tools/fuzz_build.sh): minutes, not hours.
  bash "$ROOT/tools/fuzz_build.sh" "$TARGET" >/dev/null
  BIN="$BUILD/fuzz_$TARGET"
else
  CC=clang-14 CXX=clang++-14 cmake -S "$ROOT" -B "$BUILD" -G Ninja -DMURK_FUZZ=ON -DMURK_BUILD_TESTS=OFF \
    -DMURK_BUILD_BENCH=OFF -DMURK_BUILD_PYTHON=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  cmake --build "$BUILD" --target "fuzz_$TARGET" -j "${MURK_JOBS:-1}"
  BIN="$BUILD/tests/fuzz/fuzz_$TARGET"
fi

mkdir -p "$BUILD/corpus/$TARGET" "$BUILD/artifacts/$TARGET"
cp -n "$ROOT/tests/fuzz/corpus/$TARGET/"* "$BUILD/corpus/$TARGET/" 2>/dev/null || true
DICT=()
[[ "$TARGET" == scene ]] && DICT=(-dict="$ROOT/tests/fuzz/scene.dict")
ASAN_DEFAULT=detect_leaks=1:abort_on_error=1
# (The EXR target skips PNG inputs under libFuzzer, so the PNG leak
# suppressed in lsan.supp, whose match needs fast_unwind_on_malloc=0, a
# several-fold slowdown, is not reached in a campaign.)
# Only the reader the file's extension names, not every OIIO plugin in turn.
[[ "$TARGET" == exr ]] && export OPENIMAGEIO_OPTIONS="${OPENIMAGEIO_OPTIONS:-try_all_readers=0}"
export ASAN_OPTIONS="${ASAN_OPTIONS:-$ASAN_DEFAULT}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$ROOT/tests/fuzz/lsan.supp:print_suppressions=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
# The timeout is wall time. VDB units that build large majorants (a
# motion-blur dilation up to limits::kMaxDilatedMajorantCells, a grid of
# far-apart tiles) take 0.5 s CPU on the normal build and 20-100x that
# under ASan + coverage; at nice 19 on a loaded machine the fuzzer gets a
# few percent of a core, so a 20 s or 60 s timeout caught starvation, not
# hangs (session 9: three stops, each unit under 0.6 s CPU on the normal
# build). MURK_FUZZ_NICE (default 19) and MURK_FUZZ_TIMEOUT set both.
TIMEOUT=20
[[ "$TARGET" == vdb ]] && TIMEOUT=300
TIMEOUT="${MURK_FUZZ_TIMEOUT:-$TIMEOUT}"
exec nice -n "${MURK_FUZZ_NICE:-19}" "$BIN" "$BUILD/corpus/$TARGET" "${DICT[@]}" \
  -artifact_prefix="$BUILD/artifacts/$TARGET/" -max_total_time="$SECONDS_TO_RUN" \
  -timeout="$TIMEOUT" -rss_limit_mb=4096 -max_len=65536 -print_final_stats=1 "$@"
