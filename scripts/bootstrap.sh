#!/usr/bin/env bash
# One command for a fresh Debian 12 machine (as root): installs what is missing, builds, then
#   demo  runs the demo on the bundled samples (writes out/demo/)
#   test  runs the whole test suite: fuzz smoke (30 s per reader) and ctest, on a build with
#         address + undefined sanitizers (build-san/)
# Usage: bash scripts/bootstrap.sh demo|test
set -euo pipefail
mode=${1:-}
case "$mode" in demo|test) ;; *) echo "usage: bash scripts/bootstrap.sh demo|test" >&2; exit 2;; esac
cd "$(dirname "$0")/.."
jobs=${RIGCAST_JOBS:-2}

# ---- packages (Debian 12) ----
pkgs=(cmake make g++ git pkg-config
      libeigen3-dev libtinygltf-dev libassimp-dev libopenmesh-dev libmeshoptimizer-dev
      libgtest-dev googletest libcli11-dev nlohmann-json3-dev libtbb-dev
      python3 python3-numpy python3-scipy librsvg2-bin ffmpeg)
# The test suite checks outputs with real clients: Blender 3.4, the Khronos glTF validator and
# three.js in Chromium.
[ "$mode" = test ] && pkgs+=(clang libclang-rt-14-dev clang-format blender chromium)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "== installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The Khronos glTF validator from the npm registry (pinned), into build/tools/.
if [ "$mode" = test ]; then
  if ! command -v npm >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq && apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
  fi
  if [ ! -d build/tools/node_modules/gltf-validator ] || [ ! -d build/tools/node_modules/three ] ||
     [ ! -d build/tools/node_modules/puppeteer-core ]; then
    echo "== installing gltf-validator, three and puppeteer-core (npm) into build/tools"
    mkdir -p build/tools
    npm install --prefix build/tools --no-audit --no-fund --loglevel=error \
      gltf-validator@2.0.0-dev.3.10 three@0.187.0 puppeteer-core@26.3.0 >/dev/null
  fi
fi

# ---- build ----
if [ "$mode" = demo ]; then
  echo "== building rigcast (build/)"
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DRIGCAST_SANITIZE=OFF ${RIGCAST_CMAKE_ARGS:-} \
    >/dev/null
  # Only what the demo runs: the executable and the add-on zip (the tests and benchmarks are the
  # test command's).
  cmake --build build -j"$jobs" --target rigcast rigcast_blender_zip
  bash samples/demo.sh build/cli/rigcast out/demo
  exit 0
fi

# The test suite runs on the release build (GCC -O2, as the demo's) with address + undefined
# sanitizers on: every test is also a memory-safety and UB check. build-san/ stays apart from
# the demo's build/ (where a plain `cmake --build build` also builds the benchmarks).
echo "== building rigcast with address + undefined sanitizers (build-san/)"
cmake -S . -B build-san -DCMAKE_BUILD_TYPE=Release -DRIGCAST_SANITIZE=ON -DRIGCAST_BUILD_BENCH=OFF \
      -DRIGCAST_TOOLS_DIR="$PWD/build/tools" ${RIGCAST_CMAKE_ARGS:-} >/dev/null
cmake --build build-san -j"$jobs"

# ---- fuzz smoke: every reader under libFuzzer with address + undefined sanitizers ----
fuzz_seconds=${RIGCAST_FUZZ_SECONDS:-30}
echo "== fuzz smoke: ${fuzz_seconds} s per reader, $jobs at a time (build-fuzz/)"
# -O1 with line tables only: quicker to build than -O2 -g, and findings still get file:line.
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
      "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only -DNDEBUG" \
      -DRIGCAST_FUZZ=ON -DRIGCAST_BUILD_TESTS=OFF -DRIGCAST_BUILD_BENCH=OFF >/dev/null
fuzzers=(c3d trc csv gltf obj_folder assimp_scene votes basis map params manifest)
cmake --build build-fuzz -j"$jobs" --target "${fuzzers[@]/#/fuzz_}"
fuzz_one() {
  local name=$1 work=build-fuzz/corpus-$1
  rm -rf "$work"; mkdir -p "$work"
  if build-fuzz/fuzz/fuzz_"$name" -max_total_time="$fuzz_seconds" -timeout=10 -rss_limit_mb=2048 \
       -artifact_prefix=build-fuzz/crash-"$name"- "$work" fuzz/corpus/"$name" \
       > build-fuzz/fuzz_"$name".log 2>&1; then
    echo "fuzz_$name: no finding; $(grep -Eo 'Done [0-9]+ runs' build-fuzz/fuzz_"$name".log | tail -1)"
  else
    tail -n 40 build-fuzz/fuzz_"$name".log
    echo "fuzz_$name: FINDING (see build-fuzz/fuzz_$name.log)" >&2
    return 1
  fi
}
export -f fuzz_one
export fuzz_seconds
printf '%s\n' "${fuzzers[@]}" | xargs -P "$jobs" -I{} bash -c 'fuzz_one "$1"' _ {}

# ---- the test suite ----
echo "== ctest (build-san/)"
cd build-san
ctest --output-on-failure -j"$jobs"
