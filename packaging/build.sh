#!/usr/bin/env bash
# Builds the one-folder app into dist/camplan/ and smoke-tests it:
#   the frozen `camplan --version`, a frozen `camplan optimize` of the f180-2006 case,
#   a frozen offscreen `camplan gui --screenshot`, the crew sheet, and two logs read by
#   worker processes of the frozen app (`distribution --jobs 2`).
# Usage: packaging/build.sh            (from anywhere; uses .venv-build/ in the repository)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
venv="$root/.venv-build"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q --upgrade pip >/dev/null
"$venv/bin/pip" install -q . "pyinstaller>=6.10"
rm -rf build/pyinstaller dist/camplan
"$venv/bin/pyinstaller" --noconfirm --clean --log-level WARN \
  --distpath dist --workpath build/pyinstaller packaging/camplan.spec
app="$root/dist/camplan/camplan"
[ -x "$app" ] || { echo "build.sh: $app was not built" >&2; exit 1; }
cp packaging/camplan.desktop dist/camplan/
cp resources/camplan.png dist/camplan/camplan.png

echo "== smoke test: --version"
"$app" --version
echo "== smoke test: optimize (f180-2006, 9 cameras)"
smoke="$(mktemp -d)"
# A cold cache, as on a user's first start; the app puts numba's cache under
# $XDG_CACHE_HOME/camplan/numba, never inside the bundle.
export XDG_CACHE_HOME="$smoke/cache"
unset NUMBA_CACHE_DIR
"$app" optimize --preset f180-2006 --cameras 9 --quiet --out "$smoke/layout.json" \
  | tee "$smoke/optimize.txt"
grep -q "E''' = " "$smoke/optimize.txt"
[ -s "$smoke/layout.json" ]
echo "== smoke test: gui --screenshot (offscreen)"
QT_QPA_PLATFORM=offscreen "$app" gui --screenshot "$smoke/window.png" --layout "$smoke/layout.json"
"$venv/bin/python" - "$smoke/window.png" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
w, h = struct.unpack(">II", data[16:24])
assert w >= 800 and h >= 500 and len(data) > 20000, (w, h, len(data))
print(f"screenshot {w} x {h}, {len(data)} bytes")
PY
echo "== smoke test: a fresh window on the Division A template, and the crew sheet"
QT_QPA_PLATFORM=offscreen HOME="$smoke" "$app" gui --screenshot "$smoke/fresh.png"
[ -s "$smoke/fresh.png" ]
"$app" sheet "$smoke/layout.json" --out "$smoke/sheet.pdf"
head -c 5 "$smoke/sheet.pdf" | grep -q '%PDF-' || { echo "build.sh: no PDF sheet" >&2; exit 1; }
echo "== smoke test: two logs read in two worker processes (--jobs 2)"
"$venv/bin/python" - "$smoke" <<'PY'
import sys
sys.path.insert(0, ".")
from tests.simgame import SimGame
SimGame(duration_s=3.0).write(sys.argv[1] + "/a.log")
SimGame(duration_s=3.0, seed=1).write(sys.argv[1] + "/b.log")
PY
timeout 300 "$app" distribution "$smoke/a.log" "$smoke/b.log" --jobs 2 --quiet \
  --out "$smoke/d2.npz" > /dev/null
timeout 300 "$app" distribution "$smoke/a.log" "$smoke/b.log" --jobs 1 --quiet \
  --out "$smoke/d1.npz" > /dev/null
"$venv/bin/python" - "$smoke" <<'PY'
import sys
import numpy as np
a, b = (np.load(f"{sys.argv[1]}/d{j}.npz") for j in (1, 2))
assert np.array_equal(a["counts"], b["counts"]), "--jobs 2 differs from --jobs 1"
print("frozen --jobs 2 gives the --jobs 1 distribution")
PY
n=$(find "$smoke/cache/camplan/numba" -name '*.nbi' 2>/dev/null | wc -l)
[ "$n" -gt 0 ] || { echo "build.sh: numba wrote no cache to the user folder" >&2; exit 1; }
echo "numba cache in the user folder: $n index files"
if find dist/camplan -name '*.nbi' | grep -q .; then
  echo "build.sh: numba cache files inside the bundle" >&2; exit 1
fi
rm -rf "$smoke"
echo "build.sh: dist/camplan/ built and smoke-tested"
