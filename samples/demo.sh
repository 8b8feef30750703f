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
echo "== demo done: outputs in $out"
