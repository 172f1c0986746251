#!/usr/bin/env bash
# disk_full.sh FUNCO TMP: each stage writing to a full file system (a filled 64 KiB tmpfs) exits 1 (an internal
# failure, not bad input) with the file it was writing and the system's reason, and leaves no partial file there.
# Mounting needs root (CI runs as root): skips (77) otherwise, or when the mount fails.
set -uo pipefail
funco=$1; tmp=$2
[ "$(id -u)" = 0 ] || { echo "not root: cannot mount a tmpfs; skipped"; exit 77; }
umount "$tmp/full" 2>/dev/null; rm -rf "$tmp"; mkdir -p "$tmp/full"
mount -t tmpfs -o size=64k tmpfs "$tmp/full" 2>"$tmp/mount.log" || { cat "$tmp/mount.log"; echo "mount failed: skipped"; exit 77; }
trap 'umount "$tmp/full"' EXIT

# Inputs on the ordinary disk: a held grasp of the parametric hand, a data folder of one tetrahedron.
"$funco" --cache "$tmp/cache" eval --demo --shape box --save "$tmp/g.csv" >/dev/null || exit 1
"$funco" --cache "$tmp/cache" eval --grasps "$tmp/g.csv" --out "$tmp/r.json" >/dev/null || exit 1
mkdir -p "$tmp/data/CMapDataset_filtered" "$tmp/data/data_urdf/object/prim/tet"
echo '{"train": ["prim+tet"], "validate": []}' > "$tmp/data/CMapDataset_filtered/split_train_validate_objects.json"
{
  echo "solid tet"
  for f in "0 0 0|0 .05 0|.05 0 0" "0 0 0|.05 0 0|0 0 .05" "0 0 0|0 0 .05|0 .05 0" ".05 0 0|0 .05 0|0 0 .05"; do
    IFS='|' read -r a b c <<< "$f"
    printf 'facet normal 0 0 0\nouter loop\nvertex %s\nvertex %s\nvertex %s\nendloop\nendfacet\n' "$a" "$b" "$c"
  done
  echo "endsolid tet"
} > "$tmp/data/data_urdf/object/prim/tet/tet.stl"
mkdir -p "$tmp/full/cache"
head -c 1M /dev/zero > "$tmp/full/fill" 2>/dev/null  # fills it: "No space left on device"

fail=0
# expect_full NAME PATH COMMAND...: exit 1, and the message names PATH (a prefix of the file) and the reason.
expect_full() {
  local name=$1 path=$2; shift 2
  "$@" >"$tmp/$name.log" 2>&1
  local rc=$?
  if [ $rc != 1 ] || ! grep -q -- "$path" "$tmp/$name.log" || ! grep -q "No space left on device" "$tmp/$name.log"; then
    echo "$name: exit $rc (expected 1 naming $path and 'No space left on device'):"; cat "$tmp/$name.log"; fail=1
  fi
}
f=(--data "$tmp/data" --jobs 1)
expect_full eval_out "$tmp/full/r.json" "$funco" "${f[@]}" --cache "$tmp/cache" eval --grasps "$tmp/g.csv" --out "$tmp/full/r.json"
expect_full eval_cache "$tmp/full/cache/eval/g." "$funco" "${f[@]}" --cache "$tmp/full/cache" eval --grasps "$tmp/g.csv" --force
expect_full hands "$tmp/full/cache/hands/parametric" "$funco" "${f[@]}" --cache "$tmp/full/cache" hands --hand parametric --force
expect_full objects "$tmp/full/cache/objects/prim+tet" "$funco" "${f[@]}" --cache "$tmp/full/cache" objects --resolution 16 --samples 256
expect_full grasps_filter "$tmp/full/kept" "$funco" "${f[@]}" --cache "$tmp/cache" grasps --filter "$tmp/g.csv" --out "$tmp/full/kept.csv"
expect_full generate "$tmp/full/gen.csv" "$funco" "${f[@]}" --cache "$tmp/cache" generate --hand parametric --object shape+box --n 1 --out "$tmp/full/gen.csv"
expect_full train "$tmp/full/run/" "$funco" "${f[@]}" --cache "$tmp/cache" train --grasps "$tmp/g.csv" --out "$tmp/full/run" --epochs 1 --batch 1
expect_full export "$tmp/full/glb" "$funco" "${f[@]}" --cache "$tmp/cache" export --grasps "$tmp/g.csv" --out "$tmp/full/glb"
expect_full report "$tmp/full/report" "$funco" "${f[@]}" --cache "$tmp/cache" report --results "$tmp/r.json" --out "$tmp/full/report" --renders 0

# Nothing partial: no temporary, and every file there is the filler or empty (a lock file).
left=$(find "$tmp/full" -type f ! -name fill ! -empty)
[ -z "$left" ] || { echo "files left on the full disk:"; echo "$left"; fail=1; }
[ $fail = 0 ] && echo "every stage: exit 1 naming the file and 'No space left on device', nothing partial"
exit $fail
