# Runs the rigcast executable. Its error text is what the user sees: rigcast's messages already
# name the file and field, so they are passed on verbatim.
import json
import os
import shutil
import subprocess
import tempfile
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
            raise RigcastError("rigcast executable not found: %s "
                               "(set it in the add-on's preferences)" % path)
        return path
    found = shutil.which("rigcast")
    if not found:
        raise RigcastError("rigcast executable not found on PATH "
                           "(set it in the add-on's preferences)")
    return found


def command(args):
    """The command line: rigcast's progress lines are for terminals and logs, so --quiet."""
    return [executable(), "--quiet"] + [str(a) for a in args]


def run(args, progress=None):
    """Runs rigcast with `args`; returns (stdout, stderr). Raises RigcastError on failure.
    stdout holds only what was asked for (--json, schemas); what rigcast did and wrote is on
    stderr (log_lines, warnings). `progress`, when given, is called about ten times a second
    while rigcast runs."""
    cmd = command(args)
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


class Job:
    """rigcast running in the background (for modal operators). Output goes to temp files, so
    a chatty run cannot fill a pipe and stall."""

    def __init__(self, args):
        cmd = command(args)
        self._out = tempfile.TemporaryFile()
        self._err = tempfile.TemporaryFile()
        self._t0 = time.monotonic()
        try:
            self._proc = subprocess.Popen(cmd, stdout=self._out, stderr=self._err)
        except OSError as e:
            raise RigcastError("could not run %s: %s" % (cmd[0], e))

    def running(self):
        return self._proc.poll() is None

    def elapsed(self):
        return time.monotonic() - self._t0

    def kill(self):
        self._proc.kill()
        self._proc.wait()

    def result(self):
        """(stdout, stderr) once finished; raises RigcastError as run() does."""
        self._proc.wait()
        self._out.seek(0)
        self._err.seek(0)
        out = self._out.read().decode("utf-8", "replace")
        err = self._err.read().decode("utf-8", "replace")
        if self._proc.returncode != 0:
            raise RigcastError(err.strip() or out.strip() or
                               "rigcast exited with code %d" % self._proc.returncode)
        return out, err


WARNING = "rigcast: warning: "


def warnings(stderr):
    """rigcast's "rigcast: warning: ..." lines, without the prefix."""
    return [line[len(WARNING):] for line in stderr.splitlines() if line.startswith(WARNING)]


def log_lines(stderr):
    """What rigcast did and wrote (its success lines): stderr's lines but the warnings."""
    return [line for line in stderr.splitlines()
            if line.strip() and not line.startswith(WARNING)]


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
