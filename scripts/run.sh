#!/usr/bin/env bash
# The README's main-job command: set up, build, then run pmon's main job —
#   1. the closed-loop demo (pmon demo): pmon-scorbot (MuJoCo cell), pmon-monitor and pmon-dec as
#      three processes on 127.0.0.1; 10 nominal + 2 disturbed assembly trials g1 → g10 with on-line
#      recognition; figures on the terminal, report with pictures in out/main/demo/report.md;
#   2. the off-line evaluation: simulate the paper's L-shaped assembly in MuJoCo (training, calibration and test sets from
#   three different seeds, 20 examples of each of the 25 events), train the three monitors
#   (HMM, qualitative, energy), calibrate the fusion and the sensory perception controller, and
#   evaluate every monitor and fusion policy on the unseen test set: tables on the terminal,
#   CSV/JSON and SVG pictures in out/main/.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
out=out/main
mkdir -p "$out"
pmon=build/bin/pmon
task=tasks/l_shape_planar.textproto
echo "== the closed-loop demo (pmon demo: train, 12 assembly trials, report in $out/demo)"
"$pmon" demo --task "$task" --out "$out/demo"
for set in train:101 calibration:202 test:303; do
  name=${set%%:*}
  seed=${set##*:}
  echo "== simulating the $name set (seed $seed, 20 examples per event)"
  "$pmon" simulate --task "$task" --examples-per-event 20 --seed "$seed" --out "$out/$name.pmds"
done
echo "== training, calibrating and evaluating (monitors: hmm, qualitative, energy)"
PMON_PLUGIN_DIR=build/plugins "$pmon" eval --task "$task" --train "$out/train.pmds" \
  --calibration "$out/calibration.pmds" --test "$out/test.pmds" \
  --config eval/configs/sim_default.json --report "$out/report" --csv "$out/eval.csv"
echo "== pictures and tables in $out/report"
