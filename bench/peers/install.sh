#!/usr/bin/env bash
# Installs the peer renderers for bench/peers (Debian 12, as root; idempotent):
#   libllvm19           LLVM for Mitsuba's llvm_ad_rgb variant (Debian's LLVM 15 fails: "Cannot select ... fminimum")
#   libopenvdb-tools    vdb_render
#   python3-openvdb     pyopenvdb, which murk2mitsuba.py uses to read VDB grids
#   python3-matplotlib  the chart (with Debian's numpy 1.24, which pyopenvdb is built against:
#                       a pip numpy 2 in the venv would break pyopenvdb)
#   bench/peers/.venv   mitsuba 3.9.1 (with drjit) only; --system-site-packages for the three above
#   bench/peers/.venv-cycles  bpy 4.5.17 (Blender 4.5 LTS as a Python module, Cycles on the CPU) and its own
#                       numpy 1.26, in a venv of its own (no system site-packages): bpy wants numpy >= 1.26,
#                       which would shadow the Debian numpy 1.24 that pyopenvdb needs. About 1.2 GB installed.
#                       CPython 3.11 only (Debian 12's /usr/bin/python3). bpy loads libX11 and friends even
#                       headless: libx11-6 libxext6 libxi6 libxfixes3 libxrender1 libxkbcommon0 libsm6 libice6 libgl1 (linked), libxxf86vm1 libegl1.
#                       Skip it with MURK_PEERS_NO_CYCLES=1.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
need=()
pkgs=(libllvm19 libopenvdb-tools python3-openvdb python3-matplotlib python3-numpy python3-venv)
[ "${MURK_PEERS_NO_CYCLES:-0}" = 1 ] ||
  pkgs+=(libx11-6 libxext6 libxi6 libxxf86vm1 libxfixes3 libxrender1 libxkbcommon0 libsm6 libice6 libgl1 libegl1)
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi
if [ ! -x "$here/.venv/bin/python" ]; then
  /usr/bin/python3 -m venv --system-site-packages "$here/.venv"
fi
"$here/.venv/bin/python" -c "import mitsuba; assert mitsuba.__version__ == '3.9.1'" 2>/dev/null ||
  "$here/.venv/bin/pip" install -q "mitsuba==3.9.1"
"$here/.venv/bin/python" -c "import numpy, pyopenvdb, matplotlib" ||
  { echo "install.sh: numpy/pyopenvdb/matplotlib not importable in $here/.venv (a pip numpy 2 shadowing Debian's? delete the venv and rerun)" >&2; exit 1; }
llvm="$(dpkg -L libllvm19 | grep -E '/libLLVM(-19)?\.so(\.[0-9.]+)?$' | sort | head -1)"
[ -n "$llvm" ] || { echo "install.sh: libLLVM.so not found in package libllvm19" >&2; exit 1; }
command -v vdb_render >/dev/null || { echo "install.sh: vdb_render missing after installing libopenvdb-tools" >&2; exit 1; }
cycles=""
if [ "${MURK_PEERS_NO_CYCLES:-0}" != 1 ]; then
  if [ ! -x "$here/.venv-cycles/bin/python" ]; then
    /usr/bin/python3 -m venv "$here/.venv-cycles"
  fi
  "$here/.venv-cycles/bin/python" -c "import bpy; assert bpy.app.version[:2] == (4, 5)" 2>/dev/null ||
    "$here/.venv-cycles/bin/pip" install -q "bpy==4.5.17"
  cycles="$("$here/.venv-cycles/bin/python" -c "import bpy; print('bpy', bpy.app.version_string)" 2>/dev/null | tail -1)" ||
    { echo "install.sh: bpy not importable in $here/.venv-cycles (a missing system library? run it by hand to see)" >&2; exit 1; }
  cycles=", venv $here/.venv-cycles with $cycles"
fi
echo "peers ready: venv $here/.venv, libLLVM $llvm, $(command -v vdb_render)$cycles"
