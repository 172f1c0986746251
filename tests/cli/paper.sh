#!/usr/bin/env bash
# paper.sh FUNCO CACHE TMP: `make paper-report` at the smallest sizes on the built-in hand and the demo box (no data
# folder): Table I, the four Table II models (tiny config, one epoch each, trained here), two finger scales, and the
# report with measured rows beside the paper's; a second run finds every step done.
set -euo pipefail
funco=$1; cache=$2; tmp=$3
src=$(cd "$(dirname "$0")/../.." && pwd)
rm -rf "$tmp"; mkdir -p "$tmp"
"$funco" --cache "$cache" --jobs 1 synth --hand parametric --object box --n 6 --seed 2 --out "$tmp/train.csv" >/dev/null
sed -i 's/^parametric,box,/parametric,shape+box,/' "$tmp/train.csv"
args=(FUNCO="$funco" CACHE="$cache" PAPER_DIR="$tmp/paper" PAPER_N=1 PAPER_EPOCHS=1 PAPER_CONFIG=tiny
      PAPER_HANDS=parametric PAPER_OBJECTS=shape+box PAPER_SCALES="0.8 1.2" PAPER_BENCH=0 PAPER_GRASPS="$tmp/train.csv")
make -s -C "$src" paper-report "${args[@]}" >"$tmp/log" 2>&1 || { tail -30 "$tmp/log"; exit 1; }
md=$tmp/paper/report.md
grep -q '^| paper method (IK only), measured |' "$md"
grep -q '^| ours (the steps after the IK in Commands), measured |' "$md"
for v in full nofpa nocfa none; do grep -q "^| $v (measured) |" "$md"; done
grep -q '^| nofpa (paper) | no | yes |' "$md"
grep -q '^| hand | S = 0.8 | S = 1.2 |' "$md"
test -s "$tmp/paper/plots/finger_scaling.png"
test -s "$tmp/paper/scaling/s0.8.csv" && test -s "$tmp/paper/ablation/nofpa.csv" && test -s "$tmp/paper/train/none/model.ckpt"
test -s "$tmp/paper/report.html"
grep -q -- '--finger-scale 1.2' "$tmp/paper/commands.txt"
grep -q 'fpa.*false' <("$funco" --json generate --hand parametric --object shape+box --n 1 --ckpt "$tmp/paper/train/nofpa/model.ckpt")
# Resumable: nothing is redone.
make -s -C "$src" paper-report "${args[@]}" >"$tmp/log2" 2>&1
if grep -q ' generate \| train ' "$tmp/log2"; then echo "a finished step ran again:"; cat "$tmp/log2"; exit 1; fi
echo ok
