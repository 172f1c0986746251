#!/usr/bin/env bash
# eval_mpi.sh FUNCO TMP: `funco eval --grasps` on 2 mpirun ranks (docs/scaling.md) against one process. Five
# constructed grasps of the parametric hand on three analytic shapes (shards of 3 and 2, a hand x object group split
# across the ranks): the result document rank 0 writes equals the one-process one except the CPU seconds, the
# summary is printed once, the cache entry is written (a second run reads it), and --demo is refused. Skips (77)
# without mpirun.
set -euo pipefail
funco=$1; tmp=$2
command -v mpirun >/dev/null || { echo "mpirun not found (apt-get install openmpi-bin): skipped"; exit 77; }
mpi2() { mpirun --oversubscribe --allow-run-as-root -np 2 "$funco" "$@"; }
rm -rf "$tmp"; mkdir -p "$tmp"
for s in box sphere cylinder; do "$funco" --cache "$tmp/c0" eval --demo --shape $s --save "$tmp/$s.csv" >/dev/null; done
{ cat "$tmp/box.csv"; tail -n +2 "$tmp/sphere.csv"; tail -n +2 "$tmp/cylinder.csv"; tail -n +2 "$tmp/sphere.csv"; tail -n +2 "$tmp/box.csv"; } > "$tmp/g.csv"
"$funco" --cache "$tmp/c1" eval --grasps "$tmp/g.csv" --out "$tmp/one.json" >"$tmp/one.log"
mpi2 --cache "$tmp/c2" --jobs 1 eval --grasps "$tmp/g.csv" --out "$tmp/two.json" >"$tmp/two.log" 2>&1 || { cat "$tmp/two.log"; exit 1; }
cat "$tmp/two.log"
[ "$(grep -c '^mean over hands: .* grasps (simulated)' "$tmp/two.log")" = 1 ] || { echo "summary not printed once"; exit 1; }
grep -q '"count": 5,' "$tmp/two.json"
# dump(1) puts every key on its own line and cpu_s last in each result: all else must be the same text.
diff <(grep -v '"cpu_s"' "$tmp/one.json") <(grep -v '"cpu_s"' "$tmp/two.json")
mpi2 --cache "$tmp/c2" --json eval --grasps "$tmp/g.csv" >"$tmp/cached.log" 2>&1 || { cat "$tmp/cached.log"; exit 1; }
[ "$(grep -c '"count":5' "$tmp/cached.log")" = 1 ] || { cat "$tmp/cached.log"; exit 1; }
mpi2 --cache "$tmp/c2" eval --grasps "$tmp/g.csv" | grep -q '(cached)'
if mpi2 --cache "$tmp/c2" eval --demo --shape box >"$tmp/demo.log" 2>&1; then echo "--demo ran under mpirun"; exit 1; fi
grep -q -- "--demo runs in one process" "$tmp/demo.log"
echo "eval on 2 ranks: same results as one process"
