#!/usr/bin/env bash
# Lint checks (no changes are made):
#   bash tools/lint.sh                 ruff on every Python file (config: pyproject.toml)
#   bash tools/lint.sh FILE.cpp ...    also clang-format (config: .clang-format) on the C++ files given
#   bash tools/lint.sh --cpp-all       also clang-format on every C++ file in git (CTest's
#                                      Lint.ClangFormat checks the same)
#   bash tools/lint.sh --cpp-new       also clang-format on the C++ files added since the merge base with main
# ruff comes from the project's .venv (python/requirements-dev.txt), clang-format from
# Debian's clang-format package (any of clang-format, clang-format-14..19).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

RUFF="${RUFF:-$ROOT/.venv/bin/ruff}"
[[ -x "$RUFF" ]] || RUFF="$(command -v ruff || true)"
[[ -n "$RUFF" ]] || { echo "lint.sh: ruff not found (bash tools/bootstrap.sh test installs it into .venv)" >&2; exit 2; }

cpp=()
for a in "$@"; do
  case "$a" in
    --cpp-all) mapfile -t -O "${#cpp[@]}" cpp < <(git ls-files '*.cpp' '*.h') ;;
    --cpp-new)
      base="$(git merge-base HEAD main 2>/dev/null || true)"
      [[ -n "$base" ]] || { echo "lint.sh: no branch main to compare with" >&2; exit 2; }
      mapfile -t -O "${#cpp[@]}" cpp < <(git diff --name-only --diff-filter=A "$base" -- '*.cpp' '*.h') ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) cpp+=("$a") ;;
  esac
done

status=0
echo "lint: ruff $("$RUFF" --version | cut -d' ' -f2)"
"$RUFF" check "$ROOT" || status=1

if ((${#cpp[@]})); then
  CF="${CLANG_FORMAT:-}"
  if [[ -z "$CF" ]]; then
    for c in clang-format clang-format-19 clang-format-18 clang-format-17 clang-format-16 clang-format-15 clang-format-14; do
      if command -v "$c" >/dev/null; then CF="$c"; break; fi
    done
  fi
  [[ -n "$CF" ]] || { echo "lint.sh: clang-format not found (apt-get install clang-format)" >&2; exit 2; }
  echo "lint: $CF on ${#cpp[@]} C++ files"
  "$CF" --dry-run -Werror "${cpp[@]}" || status=1
fi
exit $status
