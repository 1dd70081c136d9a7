#!/bin/bash
# PySPH 1.0b2 on fibersph's reference workload (pysph_channel.py beside this script): prints
# fluid particle updates per second for each thread count, in the format of `fibersph bench`.
# Run it in the same sitting as `fibersph bench` (timings are noisy: alternate the two, take medians).
#   docs/scripts/peers/run_pysph.sh [STEPS] [THREADS...]      e.g. ... 2000 1 2
# PySPH is installed once into a virtual environment at $PYSPH_VENV (default
# ${TMPDIR:-/tmp}/fibersph-pysph); that needs PyPI and a C compiler, and a few minutes.
set -euo pipefail
steps=${1:-2000}; shift || true
threads=${*:-"1 2"}
here=$(cd "$(dirname "$0")" && pwd)
venv=${PYSPH_VENV:-${TMPDIR:-/tmp}/fibersph-pysph}
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import pysph" 2>/dev/null; then
  echo "installing PySPH 1.0b2 into $venv" >&2
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q "numpy<2.5" "cython>=0.20" mako setuptools wheel
  "$venv/bin/pip" install -q pysph==1.0b2
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for t in $threads; do
  log="$work/t$t.log"
  if ! OMP_NUM_THREADS=$t "$venv/bin/python" "$here/pysph_channel.py" --openmp --disable-output \
      --max-steps "$steps" -d "$work/out$t" >"$log" 2>&1; then
    cat "$log" >&2; exit 1
  fi
  wall=$(awk '/Run took/ {print $3}' "$log")
  awk -v t="$t" -v s="$steps" -v w="$wall" 'BEGIN {
    printf "pysph-1.0b2 threads=%s particles=36000 steps=%s wall_s=%.2f updates_per_s=%.3e\n",
      t, s, w, 36000 * s / w }'
done
