#!/bin/sh
# Runs one add-on test script in headless Blender: run_blender.sh SCRIPT ARGS...
# Blender missing: exit 77 (ctest reports the test as skipped) with a message, or fail under CI.
script=$1
shift
if ! command -v blender >/dev/null 2>&1; then
  if [ -n "$CI" ]; then
    echo "FAIL: Blender missing in CI"
    exit 1
  fi
  echo "skipped: Blender not installed (bash scripts/bootstrap.sh test installs it)"
  exit 77
fi
# A private user folder: installing the add-on must not touch the user's Blender setup, and
# tests running in parallel must not share one.
home=$(mktemp -d)
trap 'rm -rf "$home"' EXIT
BLENDER_USER_CONFIG="$home/config" BLENDER_USER_SCRIPTS="$home/scripts" \
  blender -b --factory-startup --python-exit-code 1 --python "$script" -- "$@"
