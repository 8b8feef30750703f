# Runs the rigcast executable. Its error text is what the user sees: rigcast's messages already
# name the file and field, so they are passed on verbatim.
import json
import os
import shutil
import subprocess
import time

import bpy


class RigcastError(Exception):
    """rigcast failed; str() is its stderr (or why it could not be started)."""


def executable():
    prefs = bpy.context.preferences.addons.get(__package__)
    path = prefs.preferences.rigcast_path if prefs else ""
    if path:
        path = bpy.path.abspath(path)
        if not os.path.isfile(path):
            raise RigcastError("rigcast executable not found: %s (set it in the add-on's preferences)"
                               % path)
        return path
    found = shutil.which("rigcast")
    if not found:
        raise RigcastError("rigcast executable not found on PATH (set it in the add-on's preferences)")
    return found


def run(args, progress=None):
    """Runs rigcast with `args`; returns (stdout, stderr). Raises RigcastError on failure.
    `progress`, when given, is called about ten times a second while rigcast runs."""
    cmd = [executable()] + [str(a) for a in args]
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    except OSError as e:
        raise RigcastError("could not run %s: %s" % (cmd[0], e))
    if progress is None:
        out, err = proc.communicate()
    else:
        # Poll so the caller can keep Blender's progress indicator moving on long solves.
        while True:
            try:
                out, err = proc.communicate(timeout=0.1)
                break
            except subprocess.TimeoutExpired:
                progress()
    out = out.decode("utf-8", "replace")
    err = err.decode("utf-8", "replace")
    if proc.returncode != 0:
        text = err.strip() or out.strip() or ("rigcast exited with code %d" % proc.returncode)
        raise RigcastError(text)
    return out, err


def warnings(stderr):
    """rigcast's "rigcast: warning: ..." lines."""
    return [line for line in stderr.splitlines() if line.strip()]


def info(path, extra=()):
    out, _ = run(["info", path, "--json"] + list(extra))
    return json.loads(out)


def progress_ticker(wm, steps):
    """A progress() for run(): moves Blender's progress cursor between 0 and `steps`."""
    state = {"t0": time.monotonic()}

    def tick():
        # rigcast prints nothing while it solves; show time passing (wraps every 10 s).
        wm.progress_update(((time.monotonic() - state["t0"]) % 10.0) / 10.0 * steps)

    return tick
