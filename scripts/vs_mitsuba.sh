#!/usr/bin/env bash
# vs_mitsuba.sh [MESH.ply ...] -- `whitted render` against Mitsuba 3 on a mesh on a floor
# under one point light, 1920x1080, 1 sample a pixel (one camera and one shadow ray a
# pixel each), and the ratio of their render times (scripts/vs_mitsuba.py does the work).
#
# Set-up, once (Debian 12):
#   apt-get install -y libllvm19        # Mitsuba's llvm_ad_rgb variant compiles with it
#   python3 -m venv target/mitsuba-venv
#   target/mitsuba-venv/bin/pip install mitsuba numpy
#   cargo build --release
# Meshes: with none given, MESHES/bunny_sub3.ply (235k triangles, a scan subdivided) and
#   MESHES/engine.ply (121k, CAD), written by `python3 ../shared/bench/meshes.py MESHES`
#   (it needs numpy and assimp-utils), and a 256x256 terrain heightfield (130k) that this
#   script generates.
# Environment: WHITTED (target/release/whitted), PYTHON (target/mitsuba-venv/bin/python),
#   MESHES (/tmp/bench/meshes), ROUNDS (3), SIZE (1920x1080), VARIANT (llvm_ad_rgb).
set -u
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/.." && pwd)
WHITTED=${WHITTED:-$ROOT/target/release/whitted}
PYTHON=${PYTHON:-$ROOT/target/mitsuba-venv/bin/python}
MESHES=${MESHES:-/tmp/bench/meshes}
[ -x "${WHITTED%% *}" ] || { echo "vs_mitsuba: no $WHITTED (cargo build --release)" >&2; exit 2; }
[ -x "$PYTHON" ] || { echo "vs_mitsuba: no $PYTHON (see the set-up at the top of $0)" >&2; exit 2; }
"$PYTHON" -c 'import mitsuba' 2>/dev/null || { echo "vs_mitsuba: $PYTHON has no mitsuba (pip install mitsuba numpy)" >&2; exit 2; }
TMP=$(mktemp -d "${TMPDIR:-/tmp}/vs_mitsuba.XXXXXX") || exit 2
trap 'rm -rf "$TMP"' EXIT
if [ $# -eq 0 ]; then
  for m in bunny_sub3 engine; do
    if [ -f "$MESHES/$m.ply" ]; then set -- "$@" "$MESHES/$m.ply"
    else echo "vs_mitsuba: $MESHES/$m.ply missing (python3 ../shared/bench/meshes.py $MESHES)" >&2; fi
  done
  "$PYTHON" "$HERE/vs_mitsuba.py" --terrain "$TMP/terrain.ply" >&2 && set -- "$@" "$TMP/terrain.ply"
fi
status=0
for mesh in "$@"; do
  "$PYTHON" "$HERE/vs_mitsuba.py" "$WHITTED" "$mesh" --size "${SIZE:-1920x1080}" \
    --rounds "${ROUNDS:-3}" --variant "${VARIANT:-llvm_ad_rgb}" || status=$?
done
exit $status
