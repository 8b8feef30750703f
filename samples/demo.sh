#!/usr/bin/env bash
# The demo on the bundled samples: describe, convert and summarise the AnimFace takes.
# Usage: samples/demo.sh RIGCAST_EXE OUT_DIR
set -euo pipefail
rigcast=${1:-build/cli/rigcast}
out=${2:-out/demo}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
echo "== rigcast info: the bundled takes"
for take in "$here"/animface_*.c3d; do "$rigcast" info "$take"; done
echo "== rigcast convert: drop the 8 eye markers (41 -> 33 = 99 dims, as in the paper)"
for take in cheeks eyebrows; do
  "$rigcast" convert "$here/animface_$take.c3d" "$out/$take.trc" --drop 'Leye_.*|Reye_.*'
  "$rigcast" convert "$out/$take.trc" "$out/$take.csv"
  "$rigcast" info --json "$out/$take.csv" > "$out/$take.info.json"
  python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(f\"{sys.argv[1]}: {len(j['markers'])} markers, {j['frames']} frames at {j['rate_hz']} Hz, {j['missing']} missing\")" "$out/$take.info.json"
done
# The paper's method on the two takes as two "speakers": stabilise on forehead + nose bridge,
# drop the eye markers (33 markers = 99 dims), evaluate every k and condition.
corpus=(--speaker "cheeks=$here/animface_cheeks.c3d" --speaker "eyebrows=$here/animface_eyebrows.c3d"
        --stabilize ForeHead_M,ForeHead_L,ForeHead_R,NoseTop --drop 'Leye_.*|Reye_.*')
echo "== rigcast pca evaluate (the paper's objective evaluation)"
"$rigcast" pca evaluate "${corpus[@]}" --out "$out/pca_evaluation"
echo "== rigcast pca fit / project / reconstruct (k = 33, as the paper chose)"
"$rigcast" pca fit "${corpus[@]}" --out "$out/basis.json"
"$rigcast" pca project --basis "$out/basis.json" --markers "$here/animface_cheeks.c3d" --k 33 \
  --out "$out/cheeks_k33.f32"
"$rigcast" pca reconstruct --basis "$out/basis.json" --params "$out/cheeks_k33.f32" \
  --mean-from "$here/animface_cheeks.c3d" --out "$out/cheeks_k33.c3d"
"$rigcast" info "$out/cheeks_k33.c3d" | head -3
# The paper's perceptual test (section 4.2): a plan from the evaluation, simulated viewers'
# votes, their analysis (Fig. 5, Table 2, the choice of k), and two rendered comparisons.
echo "== rigcast perception plan / simulate / analyze / render"
"$rigcast" perception plan --eval "$out/pca_evaluation" --sentences 1 --subjects 40 --seed 1 \
  --out "$out/perception_plan"
"$rigcast" perception simulate --plan "$out/perception_plan" --out "$out/votes.csv" --seed 1
"$rigcast" perception analyze "$out/votes.csv" --plan "$out/perception_plan" \
  --out "$out/perception_analysis"
# Comparisons 21 and 40: target cheeks, method "all" (the basis above), bins 1 and 20 (k = d).
"$rigcast" perception render --plan "$out/perception_plan" --basis "$out/basis.json" \
  --speaker "cheeks=$here/animface_cheeks.c3d" --comparisons 21,40 --max-frames 240 \
  --out "$out/perception_videos"
# Retargeting: both captured takes, and the k = 33 reconstruction, onto the bundled character.
echo "== rigcast retarget: captured takes onto the Rocketbox character (animated glTF)"
"$rigcast" info "$here/characters/rocketbox_male_08.glb"
"$rigcast" retarget --character "$here/characters/rocketbox_male_08.glb" \
  --map "$here/characters/rocketbox_male_08.map.json" \
  --markers "$here/animface_cheeks.c3d" --markers "$here/animface_eyebrows.c3d" \
  --out "$out/rocketbox_male_08_animated.glb" --report "$out/retarget_report.json" \
  --preview "$out/previews/blendshape"
echo "== rigcast retarget: PCA parameters (k = 33) onto the same character"
"$rigcast" retarget --character "$here/characters/rocketbox_male_08.glb" \
  --map "$here/characters/rocketbox_male_08.map.json" \
  --params "$out/cheeks_k33.f32" --basis "$out/basis.json" --speaker cheeks \
  --out "$out/rocketbox_male_08_from_pca.glb"
echo "== rigcast retarget: the same takes with the jaw bone driven (hybrid: Bip01 MJaw, then shapes)"
"$rigcast" retarget --character "$here/characters/rocketbox_male_08.glb" \
  --map "$here/characters/rocketbox_male_08.map.json" --solver hybrid \
  --markers "$here/animface_cheeks.c3d" --markers "$here/animface_eyebrows.c3d" \
  --out "$out/rocketbox_male_08_hybrid.glb" --report "$out/retarget_hybrid_report.json" \
  --preview "$out/previews/hybrid"
echo "== rigcast batch: takes and PCA parameters onto every bundled character (samples/batch.json)"
RIGCAST_DEMO_OUT="$(cd "$out" && pwd)" "$rigcast" batch "$here/batch.json" \
  --preview "$out/batch/sheets"
glb="$(cd "$out" && pwd)/rocketbox_male_08_animated.glb"
echo "== demo done: outputs in $out. Open:"
echo "   $out/pca_evaluation/report.html       the paper's objective evaluation (Fig. 3, 4, Table 1)"
echo "   $out/perception_analysis/report.html  the perceptual test's analysis (of simulated votes)"
echo "   $out/perception_videos/*.mp4          two comparisons as the viewers would see them"
echo "   $out/retarget_report.html             the retargets, with contact sheets of the face"
echo "   $out/previews/*/*.png                 the contact sheets (blendshape and hybrid solves)"
echo "   $out/batch/report.html                the batch run, with each item's sheet"
echo "   the animated character in Blender 3.4 (the numpy line is the fix the add-on also applies):"
echo "     blender --python-expr \"import numpy, bpy; numpy.bool = bool; bpy.ops.wm.read_factory_settings(use_empty=True); bpy.ops.import_scene.gltf(filepath='$glb')\""
