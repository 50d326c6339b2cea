#!/usr/bin/env bash
# Run the benchmarks of NEW_CHECKOUT against the library of OLD_CHECKOUT and of NEW_CHECKOUT, alternately, in
# several rounds (old/new in one round, new/old in the next, so that a drift of the machine's speed affects both),
# save every JSON report, then print the comparison (benchmarks/compare.py).
#
#   benchmarks/run_side_by_side.sh [options] OLD_CHECKOUT NEW_CHECKOUT
#     --rounds N      rounds (default 3)
#     --quick         the smallest settings (a check that everything runs; the figures then mean little)
#     --out DIR       where the reports go (default NEW_CHECKOUT/benchmarks/results/side_by_side-<time>)
#     --benches LIST  which benchmarks, comma-separated (default modes,simulate,stability,fmu,logging)
#     --paper         bench_stability also times 'blade-sim paper' end to end
#     --no-warmup     skip the warm-up round (one quick run of each benchmark on each side, not kept)
#
# Each run is  PYTHONPATH=<checkout> python NEW_CHECKOUT/benchmarks/bench_x.py ... --json <report>  from a neutral
# folder, so that the scripts (the same on both sides) measure the blade_sim, viewers and fmu packages of
# <checkout>. Python's bytecode, numba's caches and the FMU's kernel cache are kept under
# ${BENCH_CACHE:-$HOME/.cache/blade-sim-bench} (PYTHONPYCACHEPREFIX, NUMBA_CACHE_DIR, BLADE_SIM_CACHE_DIR): nothing
# is written into either checkout, and the compiled kernels persist from run to run. PYTHON (default: python3 on
# PATH, e.g. an activated venv) must have the dependencies installed.
set -euo pipefail

rounds=3 quick=0 out="" benches="modes,simulate,stability,fmu,logging" paper=0 warmup=1
while [[ $# -gt 0 && $1 == --* ]]; do
  case $1 in
    --rounds) rounds=$2; shift 2 ;;
    --quick) quick=1; shift ;;
    --out) out=$2; shift 2 ;;
    --benches) benches=$2; shift 2 ;;
    --paper) paper=1; shift ;;
    --no-warmup) warmup=0; shift ;;
    *) echo "run_side_by_side.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [[ $# -ne 2 ]]; then
  sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
old=$(cd "$1" && pwd) new=$(cd "$2" && pwd)
py=${PYTHON:-python3}
for c in "$old" "$new"; do
  [[ -d $c/blade_sim ]] || { echo "run_side_by_side.sh: $c has no blade_sim package" >&2; exit 2; }
done
[[ -f $new/benchmarks/_report.py ]] || { echo "run_side_by_side.sh: $new/benchmarks has no _report.py" >&2; exit 2; }
out=${out:-$new/benchmarks/results/side_by_side-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$out/old" "$out/new"
out=$(cd "$out" && pwd)
cache=${BENCH_CACHE:-$HOME/.cache/blade-sim-bench}
mkdir -p "$cache/pycache" "$cache/numba" "$cache/fmu"
export PYTHONPYCACHEPREFIX=$cache/pycache NUMBA_CACHE_DIR=$cache/numba BLADE_SIM_CACHE_DIR=$cache/fmu
work=$(mktemp -d)  # the neutral working folder (no package in it)
trap 'rm -rf "$work"' EXIT

# the options of each benchmark: full (the scripts' defaults) and quick
args_full() {
  case $1 in
    stability) [[ $paper == 1 ]] && echo "--paper" || true ;;
    *) ;;
  esac
}
args_quick() {
  case $1 in
    modes) echo "--repeats 3" ;;
    simulate) echo "--revs 1 --repeats 1 --calls 100" ;;
    stability) echo "--points 4 --repeats 1$([[ $paper == 1 ]] && echo ' --paper')" ;;
    fmu) echo "--revs 0.2 --repeats 1" ;;
    logging) echo "--revs 5 --repeats 1" ;;
  esac
}

run() {  # run SIDE BENCH ROUND ARGS...: one benchmark against one checkout
  local side=$1 bench=$2 round=$3; shift 3
  local lib; [[ $side == old ]] && lib=$old || lib=$new
  local report=$out/$side/bench_$bench-r$round.json log=$out/$side/bench_$bench-r$round.log
  [[ $round == warmup ]] && report=$work/warmup.json
  echo "== round $round, $side ($lib): bench_$bench $*"
  if (cd "$work" && PYTHONPATH=$lib "$py" "$new/benchmarks/bench_$bench.py" "$@" --json "$report") >"$log" 2>&1; then
    grep -v '^(figures written' "$log" | sed 's/^/   /'
    "$py" -c 'import json, sys; d = json.load(open(sys.argv[1]))["library"]
if d["path"] != sys.argv[2] or d.get("foreign_modules"):
    print("   WARNING: measured", d["path"], "(wanted", sys.argv[2] + "), foreign modules:", d.get("foreign_modules"))
' "$report" "$lib"
  else
    echo "   FAILED (see $log):"; tail -5 "$log" | sed 's/^/   /'
  fi
  [[ $round == warmup ]] && rm -f "$report" "$log" || true
}

IFS=, read -r -a list <<<"$benches"
if [[ $warmup == 1 ]]; then  # compile or load every kernel once per side before anything is timed
  for b in "${list[@]}"; do
    # shellcheck disable=SC2046
    run old "$b" warmup $(args_quick "$b")
    # shellcheck disable=SC2046
    run new "$b" warmup $(args_quick "$b")
  done
fi
for ((r = 1; r <= rounds; r++)); do
  if ((r % 2)); then order=(old new); else order=(new old); fi
  for b in "${list[@]}"; do
    for side in "${order[@]}"; do
      if [[ $quick == 1 ]]; then a=$(args_quick "$b"); else a=$(args_full "$b"); fi
      # shellcheck disable=SC2086
      run "$side" "$b" "$r" $a
    done
  done
done
echo
echo "reports in $out (old: $old, new: $new)"
"$py" "$new/benchmarks/compare.py" "$out/old" "$out/new"  # exit status 1: a figure more than 10 % worse
