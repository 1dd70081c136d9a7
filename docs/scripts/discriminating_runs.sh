#!/usr/bin/env bash
# The discriminating runs of docs/fluid-fidelity.md ("Which choice moves the numbers"): a case
# run four times with its fiber nudged by 0, ±1e-9 and 2e-9 m (the run-to-run spread), and once
# with each of the choices below changed, one at a time.
#
#   docs/scripts/discriminating_runs.sh [CASE] [OUT] [--set KEY=VALUE ...]
#
# CASE defaults to `demo` (the 3.3 cm case at dx = 2 mm, to t = 1.5 s), OUT to runs/discriminate;
# the --set arguments go to every run (e.g. `--set domain.dx=0.001` for the paper's resolution,
# with CASE paper-flex-3.3 and `--set time.t_end=1.5`). JOBS (default 2) runs go at a time, each
# on one thread; a finished run is kept and a run is not restarted when its run.json says
# "finished", so the script can be started again after an interruption (an interrupted run
# starts over). FIBERSPH names the binary (default target/release/fibersph). Then:
#
#   python3 docs/scripts/discriminate.py --group OUT/n0 OUT/np OUT/nm OUT/n3 --candidate OUT/...
#
# The fiber's centre in the nudges is the built-in cases' [0.1, 0.045]; the doubled EA is 2 x the
# "auto" value of the paper's cases (17640 N/m, `fibersph check` prints it).
set -euo pipefail
case_name=${1:-demo}
out=${2:-runs/discriminate}
shift $(( $# > 2 ? 2 : $# ))
bin=${FIBERSPH:-target/release/fibersph}
jobs=${JOBS:-2}
mkdir -p "$out"

runs=(
  "n0"
  "np --set fiber.0.center=[0.100000001,0.045]"
  "nm --set fiber.0.center=[0.099999999,0.045]"
  "n3 --set fiber.0.center=[0.100000002,0.045]"
  "porous-thin --set porous.thickness=0.025"
  "porous-at-0.3 --set porous.x_start=0.3"
  "porous-0.1-from-0.35 --set porous.x_start=0.35 --set porous.thickness=0.1"
  "porous-0.1-reaching-fiber --set porous.thickness=0.1"
  "porous-off --set porous.enabled=false"
  "walls-balance --set walls.image_velocity=balance"
  "with-fibers --set cohesion.with_fibers=true"
  "cohesion-off --set cohesion.enabled=false"
  "ends-inset --set fiber.0.ends=inset"
  "c_m-2 --set fiber.0.c_m=2.0"
  "ea-x2 --set fiber.0.ea=35280"
  "cfl-0.125 --set time.cfl=0.125"
  "cfl-0.5-k2 --set time.cfl=0.5 --set time.fiber_substeps=2"
  "fiber-pressure-continuity --set fluid.fiber_pressure=continuity"
  "delta-0 --set fluid.density_diffusion=0"
)

one() {
  local name=$1
  shift
  if [ -f "$out/$name/run.json" ] && grep -q '"finished"' "$out/$name/run.json"; then
    echo "$name: finished before"
    return 0
  fi
  rm -rf "${out:?}/$name"
  if "$bin" run "$case_name" --out "$out/$name" --threads 1 --set output.vtk_every=0 "$@" \
    >"$out/$name.log" 2>&1; then
    "$bin" analyze "$out/$name" >"$out/$name.analyze.log" 2>&1 || true
    echo "$name: finished"
  else
    echo "$name: stopped (exit $?; $out/$name.log)"
  fi
}
export -f one
export bin out case_name
for r in "${runs[@]}"; do
  # Each line: the run's name, its own --set pairs, then the common ones.
  echo "$r $*"
done | xargs -P "$jobs" -L 1 bash -c 'one "$@"' _
