#!/usr/bin/env bash
# Kane 1987 beam: SymPy/PyDy (Cython RHS + SciPy Radau) against the whole `kanegen simulate`
# process at equal tip error. Needs python3 with sympy, pydy, scipy, numpy and cython (and a
# C compiler for pydy's Cython module); without them it prints "skipped: ..." and exits 0.
# Usage: benches/pydy/run.sh [options of kane1987_pydy.py, e.g. --repeats 50]
# The derived equations and the compiled module are cached in target/pydy-cache/ (remove it
# to time derivation and compilation again).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
py="${PYTHON:-python3}"
if ! command -v "$py" >/dev/null 2>&1; then
    echo "skipped: $py not found (the PyDy comparison needs python3 with sympy, pydy, scipy, numpy, cython)"
    exit 0
fi
missing="$("$py" - <<'PY'
import importlib.util, sys
need = ["sympy", "pydy", "scipy", "numpy", "Cython", "setuptools"]
print(" ".join(m for m in need if importlib.util.find_spec(m) is None))
if sys.version_info < (3, 11):
    print("python>=3.11 (tomllib)")
PY
)"
if [ -n "$missing" ]; then
    echo "skipped: $py lacks $missing (pip install sympy pydy scipy numpy cython setuptools)"
    exit 0
fi
if ! command -v cc >/dev/null 2>&1 && ! command -v gcc >/dev/null 2>&1; then
    echo "skipped: no C compiler for pydy's Cython module"
    exit 0
fi
exe="$root/target/release/kanegen"
if [ ! -x "$exe" ] || ! "$exe" list 2>/dev/null | grep -q '^kane1987_beam '; then
    (cd "$root" && cargo build --release --quiet)
fi
exec "$py" "$root/benches/pydy/kane1987_pydy.py" --kanegen "$exe" "$@"
