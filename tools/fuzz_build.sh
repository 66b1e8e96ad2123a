#!/usr/bin/env bash
# Builds one libFuzzer target from only the murk sources it needs (clang 14,
# ASan + UBSan + libFuzzer coverage), without building the whole library
# under ASan (which takes too long on a loaded machine). The sources are the
# same files the library is built from, so the same code is fuzzed.
#   bash tools/fuzz_build.sh TARGET      -> $BUILD/fuzz_TARGET
#   TARGET: scene | obj | vdb | exr
# tools/fuzz.sh uses it (MURK_FUZZ_DIRECT=1, the default) to build and then run.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${MURK_FUZZ_BUILD_DIR:-$ROOT/build-fuzz}"
TARGET="${1:?usage: fuzz_build.sh scene|obj|vdb|exr}"
CXX="${CXX_FUZZ:-clang++-14}"
FLAGS=(-std=c++17 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined
       -fno-sanitize-recover=undefined -DMURK_FUZZING_BUILD -DMURK_VERSION=\"fuzz\" -I"$ROOT/src"
       -I/usr/include/OpenEXR -I/usr/include/Imath)

case "$TARGET" in
  scene) SRCS=(scene/scene_parse.cpp scene/json_reader.cpp scene/validate_limits.cpp scene/frames.cpp
               scene/obj.cpp core/byte_size.cpp); LIBS=() ;;
  obj)   SRCS=(scene/obj.cpp); LIBS=() ;;
  vdb)   SRCS=(media/vdb_medium.cpp media/blackbody.cpp core/interrupt.cpp)
         LIBS=(-lopenvdb -ltbb -lImath -lblosc -lz -lpthread)
         # TBB's concurrent_hash_map (OpenVDB's accessor registry, in every
         # Tree destructor) casts a marker pointer (0x3) to a node: UBSan's
         # alignment check stops the first input. Not murk's code.
         FLAGS+=(-fno-sanitize=alignment
                 -fsanitize-coverage-ignorelist="$ROOT/tests/fuzz/vdb_coverage_ignore.txt") ;;
  exr)   SRCS=(image/image_io.cpp image/exr_header.cpp image/image_check.cpp core/interrupt.cpp)
         LIBS=(-lOpenImageIO -lOpenImageIO_Util -lpthread) ;;
  *) echo "unknown target $TARGET" >&2; exit 2 ;;
esac

OBJDIR="$BUILD/obj"
[[ "$TARGET" == vdb ]] && OBJDIR="$BUILD/obj-vdb"
mkdir -p "$OBJDIR"
OBJS=()
for s in "${SRCS[@]}" "FUZZ:fuzz_$TARGET.cpp"; do
  if [[ "$s" == FUZZ:* ]]; then src="$ROOT/tests/fuzz/${s#FUZZ:}"; else src="$ROOT/src/$s"; fi
  o="$OBJDIR/$(echo "${s#FUZZ:}" | tr / _).o"
  # Rebuild when the source or any murk header is newer than the object.
  if [[ ! -f "$o" || "$src" -nt "$o" ]] || find "$ROOT/src" -name '*.h' -newer "$o" | grep -q .; then
    echo "compiling $s" >&2
    nice -n 19 "$CXX" "${FLAGS[@]}" -c "$src" -o "$o"
  fi
  OBJS+=("$o")
done
nice -n 19 "$CXX" -fsanitize=fuzzer,address,undefined "${OBJS[@]}" "${LIBS[@]}" -o "$BUILD/fuzz_$TARGET"
echo "$BUILD/fuzz_$TARGET"
