#!/bin/sh
# three.js in a real browser (issue 24): rigcast's glTF outputs (blendshape, bone, hybrid, a
# .gltf with its .bin, a multi-clip batch file, ARKit CSV onto ICT and an FBX character) played
# by three.js's GLTFLoader and AnimationMixer in headless Chromium, every sampled morph weight
# and bone rotation checked against the file (1e-4), a screenshot of each face at its widest
# frame kept in ARTIFACTS. Then every glTF the other tests wrote and kept in KEPT_DIR
# (RIGCAST_KEEP_GLTF), the same way; the ones rigcast did not write (test inputs) need only load.
# Usage: run_three.sh RIGCAST SOURCE_DIR TOOLS_DIR ARTIFACTS_DIR SHARED_DATA_DIR [KEPT_DIR]
# Chromium or the npm packages missing: exit 77 (skipped) with a message, or fail under CI.
set -eu
rigcast=$1 src=$2 tools=$3 artifacts=$4 shared=${5:-}/rigs kept=${6:-}
chromium=$(command -v chromium || true)
if [ -z "$chromium" ] || [ ! -d "$tools/node_modules/three" ] ||
   [ ! -d "$tools/node_modules/puppeteer-core" ] || ! command -v node >/dev/null 2>&1; then
  if [ -n "${CI:-}" ]; then
    echo "FAIL: Chromium, node, three or puppeteer-core missing in CI"
    exit 1
  fi
  echo "skipped: no Chromium / three / puppeteer-core (bash scripts/bootstrap.sh test installs them)"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
s="$src/samples"
char="$s/characters/rocketbox_male_08.glb" map="$s/characters/rocketbox_male_08.map.json"
"$rigcast" retarget --character "$char" --map "$map" --markers "$s/animface_cheeks.c3d" \
  --head-joint "Bip01 Head" --out "$work/blendshape_head.glb" >/dev/null
"$rigcast" retarget --character "$char" --map "$map" --markers "$s/animface_cheeks.c3d" \
  --markers "$s/animface_eyebrows.c3d" --solver hybrid --out "$work/hybrid_two_clips.gltf" >/dev/null
"$rigcast" retarget --character "$char" --map "$map" --markers "$s/animface_eyebrows.c3d" \
  --solver bone --out "$work/bone.glb" >/dev/null
"$rigcast" retarget --character "$char" --map "$map" --markers "$s/animface_cheeks.c3d" \
  --out "$work/cheeks.csv" >/dev/null
files="$work/blendshape_head.glb $work/hybrid_two_clips.gltf $work/bone.glb"

if [ -d "$shared" ]; then
  "$rigcast" retarget --character "$shared/ict-facekit" --neutral generic_neutral_mesh.obj \
    --weights "$work/cheeks.csv" --out "$work/ict_from_csv.glb" >/dev/null
  "$rigcast" retarget --character "$shared/rocketbox/Female_Adult_01_facial.fbx" \
    --weights "$work/cheeks.csv" --out "$work/female_fbx_from_csv.glb" >/dev/null
  files="$files $work/ict_from_csv.glb $work/female_fbx_from_csv.glb"
fi
# shellcheck disable=SC2086
node "$src/tests/three/three_check.mjs" --chromium "$chromium" --modules "$tools/node_modules" \
  --shots "$artifacts" $files
if [ -n "$kept" ] && [ -d "$kept" ]; then
  find "$kept" \( -name '*.glb' -o -name '*.gltf' \) | sort > "$work/kept.txt"
  echo "kept test outputs: $(wc -l < "$work/kept.txt") glTF files from $kept"
  # Paths from the list, one per line (test names hold no newlines); xargs -d keeps spaces.
  xargs -d '\n' node "$src/tests/three/three_check.mjs" --chromium "$chromium" \
    --modules "$tools/node_modules" --shots "$artifacts/kept" --root "$kept" \
    --inputs-may-be-static 1 < "$work/kept.txt" > "$work/kept.out" || status=$?
  grep -v '"ok":true' "$work/kept.out" || true
  echo "kept test outputs played: $(grep -c '"ok":true' "$work/kept.out") of $(wc -l < "$work/kept.txt")"
  exit "${status:-0}"
fi
