#!/usr/bin/env bash
# Sets up a Debian 12 machine for murk (as root), builds it, and then either
# renders the default scene ("demo") or runs every test ("test").
#   bash tools/bootstrap.sh demo    # install, build, render scenes/cloud.json to out/
#   bash tools/bootstrap.sh test    # install, build, run CTest and pytest
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${MURK_BUILD_DIR:-$ROOT/build}"
VENV="$ROOT/.venv"
JOBS="${MURK_JOBS:-$(nproc)}"
# Lets ccache share objects between checkouts in different folders.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$ROOT}"
MODE="${1:-demo}"

say() { echo "[bootstrap $(date +%H:%M:%S)] $*"; }

APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config ccache
  libopenvdb-dev libboost-iostreams-dev libembree-dev libopenimageio-dev
  libopenexr-dev libtbb-dev libgtest-dev nlohmann-json3-dev libopenvdb-tools libnanoflann-dev
  python3 python3-venv python3-dev pybind11-dev
  chromium clang-format
)

install_packages() {
  local missing=()
  for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    say "installing: ${missing[*]}"
    if [[ $(id -u) -ne 0 ]]; then echo "bootstrap: need root to apt-get install ${missing[*]}" >&2; exit 1; fi
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
  else
    say "apt packages present"
  fi
}

setup_venv() {
  # Debian's own python3, so the venv matches the system libraries.
  if [[ ! -x "$VENV/bin/python" ]]; then
    say "creating Python venv in $VENV"
    /usr/bin/python3 -m venv "$VENV"
  fi
  # Reinstall whenever the requirements file changed since the last install,
  # so an existing venv picks up newly added packages.
  local stamp="$VENV/.murk-requirements.sha256" want
  want="$(sha256sum "$ROOT/python/requirements-dev.txt" | cut -d' ' -f1)"
  if [[ "$(cat "$stamp" 2>/dev/null)" != "$want" ]] ||
     ! "$VENV/bin/python" -c "import pytest, numpy, distributed, matplotlib, pxr, playwright" 2>/dev/null; then
    say "installing Python packages"
    "$VENV/bin/pip" install -q --disable-pip-version-check -r "$ROOT/python/requirements-dev.txt"
    echo "$want" > "$stamp"
  fi
}

build() {
  say "configuring and building (Release, $JOBS jobs)"
  # The Python module must be built for the venv's interpreter (Debian's),
  # not whichever python3 comes first on PATH.
  # The test command (what CI runs) treats warnings as errors; MURK_WERROR
  # overrides that either way.
  if [[ "$MODE" == test && -z "${MURK_WERROR:-}" ]]; then MURK_WERROR=ON; fi
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=/usr/bin/python3 \
    ${MURK_WERROR:+-DMURK_WERROR=$MURK_WERROR} >/dev/null
  cmake --build "$BUILD" -j "$JOBS"
}

# Makes `import murk` in the venv load the module just built: python/CMakeLists.txt
# assembles the package in $BUILD/python/murk, and a .pth file puts $BUILD/python
# on the venv's sys.path (no pip install needed).
link_python_module() {
  local site
  site="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
  echo "$BUILD/python" > "$site/murk-build.pth"
}

scene_data() {
  mkdir -p "$ROOT/scenes/generated"
  if [[ ! -f "$ROOT/scenes/generated/cloud.vdb" ]]; then
    "$BUILD/tools/murk" gen-cloud "$ROOT/scenes/generated/cloud.vdb"
  fi
  if [[ ! -f "$ROOT/scenes/generated/fireball.vdb" ]]; then
    "$BUILD/tools/murk" gen-fireball "$ROOT/scenes/generated/fireball.vdb"
  fi
}

install_packages
setup_venv
build
link_python_module
scene_data

case "$MODE" in
  demo)
    mkdir -p "$ROOT/out"
    "$BUILD/tools/murk" render "$ROOT/scenes/cloud.json" -o "$ROOT/out/cloud.exr" --preview "$ROOT/out/cloud.png"
    say "wrote $ROOT/out/cloud.exr and $ROOT/out/cloud.png"
    ;;
  test)
    say "running C++ tests"
    ctest --test-dir "$BUILD" -j "$JOBS" --output-on-failure --timeout 600
    say "running Python tests"
    MURK_BIN="$BUILD/tools/murk" "$VENV/bin/python" -m pytest -q "$ROOT/tests/python"
    ;;
  *)
    echo "usage: bootstrap.sh demo|test" >&2
    exit 2
    ;;
esac
