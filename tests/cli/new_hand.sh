#!/usr/bin/env bash
# new_hand.sh FUNCO CACHE TMP: a hand annotated outside the source tree (a copy of revo2's annotation under another
# name, in a temporary folder) goes through generate, eval and report with --annotations, while the shipped hands
# stay found; the report counts it as unseen. Skips (77) without the data folder.
set -euo pipefail
funco=$1; cache=$2; tmp=$3
data=${FUNCO_DATA:-$(dirname "$0")/../../../shared/data}
if [ ! -d "$data/data_urdf" ]; then echo "SKIP: no data folder ($data; set FUNCO_DATA)"; exit 77; fi
rm -rf "$tmp"; mkdir -p "$tmp/annotations"
src=$(dirname "$0")/../../datasets/annotations/revo2.yaml
sed 's/^hand: revo2$/hand: myhand/' "$src" > "$tmp/annotations/myhand.yaml"
run() { "$funco" --data "$data" --cache "$cache" --annotations "$tmp/annotations" "$@"; }
run annotate --hand myhand --check | grep -q "is valid"
run annotate --hand allegro --check | grep -q "is valid"   # the shipped hands are still there
run generate --hand myhand --object ycb+lemon --n 2 --seed 3 --out "$tmp/g.csv" >/dev/null
grep -q '^myhand,ycb+lemon,' "$tmp/g.csv"
run eval --grasps "$tmp/g.csv" --out "$tmp/r.json" >/dev/null
run report --results "$tmp/r.json" --out "$tmp/report" >/dev/null
grep -q 'myhand (unseen)' "$tmp/report/report.md"
# Without the folder the hand is unknown, and the error says how to add one.
if out=$("$funco" --data "$data" --cache "$cache" eval --grasps "$tmp/g.csv" --out "$tmp/r2.json" --force 2>&1); then
  echo "eval without --annotations should fail"; exit 1
fi
grep -q -- "--annotations DIR or FUNCO_ANNOTATIONS" <<<"$out"
echo "ok"
