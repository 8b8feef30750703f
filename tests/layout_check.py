#!/usr/bin/env python3
"""Holds the source tree to the layout the README's "How the code is organised" draws.

- Every `#include "rigcast/<folder>/..."` in a library folder points along an allowed arrow
  (ALLOWED below), so there is no back edge and no cycle.
- An installed header includes no internal one (the INTERNAL lists of CMakeLists.txt), so the
  installed package compiles on its own.
- No library folder names a command-line flag in a string literal: only cli/ knows flags.
- Every included rigcast header exists.
- No function in a library folder or cli/ is longer than 150 lines, unless the comment right
  above it says why it is long (a line containing "long because").

Usage: layout_check.py SOURCE_DIR. Prints one line per finding and exits 1 if there is any.
"""
import os
import re
import sys

# folder -> the folders it may include (besides itself). cli/ may include every library folder.
ALLOWED = {
    "core": set(),
    "take": {"core"},
    "rig": {"core"},
    "media": {"core"},
    "pca": {"take", "core"},
    "retarget": {"rig", "take", "core"},
    "perception": {"pca", "media", "take", "core"},
    "app": {"retarget", "perception", "pca", "media", "rig", "take", "core"},
}
ALLOWED["cli"] = set(ALLOWED) | {"cli"}

INCLUDE = re.compile(r'^\s*#\s*include\s+"rigcast/([a-z_]+)/([^"]+)"', re.M)
# A string literal that starts with a long flag ("--scale: ...", "--k says"), or such a flag
# after a space inside a literal ("pass --static-only").
FLAG = re.compile(r'"(?:(?:[^"\\\n]|\\.)*?[ (/,\'])?--[a-z][a-z0-9-]*(?:[^"\\\n]|\\.)*"')


MAX_FUNCTION_LINES = 150


def long_functions(rel, lines):
    """Functions (a definition at column 0 whose body closes with '}' at column 0) longer than
    MAX_FUNCTION_LINES, as findings."""
    out = []
    i = 0
    while i < len(lines):
        line = lines[i]
        starts = (line and not line[0].isspace() and "(" in line and
                  not line.startswith(("//", "#", "}", "namespace", "using", "template", "struct",
                                       "class", "enum", "extern", "static_assert")))
        if starts:
            j = i
            while j < len(lines) and not lines[j].rstrip().endswith(("{", ";", "}")):
                j += 1
            if j < len(lines) and lines[j].rstrip().endswith("{"):
                k = j + 1
                while k < len(lines) and lines[k] != "}":
                    k += 1
                n = k - i + 1
                above = lines[i - 1] if i > 0 else ""
                if n > MAX_FUNCTION_LINES and "long because" not in above:
                    out.append(f"{rel}:{i + 1}: a function of {n} lines (at most "
                               f"{MAX_FUNCTION_LINES}, or say why above it): {line[:60]}")
                i = k
        i += 1
    return out


def internal_headers(root):
    text = open(os.path.join(root, "CMakeLists.txt")).read()
    out = set()
    for m in re.finditer(r"rigcast_module\(\s*([a-z_]+)([^)]*)\)", text):
        name, args = m.group(1), m.group(2).split()
        if "INTERNAL" in args:
            for h in args[args.index("INTERNAL") + 1:]:
                out.add(f"{name}/{h}")
    return out


def strip_comments(src):
    src = re.sub(r"/\*.*?\*/", "", src, flags=re.S)
    return re.sub(r"//[^\n]*", "", src)


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.dirname(__file__))
    internal = internal_headers(root)
    findings = []
    for folder in ALLOWED:
        base = os.path.join(root, folder)
        if not os.path.isdir(base):
            findings.append(f"{folder}/: missing folder")
            continue
        for dirpath, _, files in os.walk(base):
            for f in sorted(files):
                if not f.endswith((".h", ".cpp", ".inc")):
                    continue
                path = os.path.join(dirpath, f)
                rel = os.path.relpath(path, root)
                src = open(path, encoding="utf-8", errors="replace").read()
                for m in INCLUDE.finditer(src):
                    target, hdr = m.group(1), f"{m.group(1)}/{m.group(2)}"
                    if not os.path.isfile(os.path.join(root, hdr)):
                        findings.append(f"{rel}: includes {hdr}, which does not exist")
                    if target != folder and target not in ALLOWED[folder]:
                        findings.append(f"{rel}: includes {hdr}: {folder}/ may not depend on "
                                        f"{target}/ (allowed: {sorted(ALLOWED[folder]) or 'none'})")
                    public = rel.endswith(".h") and rel.replace(os.sep, "/") not in internal
                    if public and folder != "cli" and hdr in internal:
                        findings.append(f"{rel}: an installed header includes the internal {hdr}")
                findings.extend(long_functions(rel, src.split("\n")))
                if folder != "cli":
                    for lineno, line in enumerate(strip_comments(src).split("\n"), 1):
                        for lit in FLAG.findall(line):
                            findings.append(f"{rel}:{lineno}: a library names a command-line flag: "
                                            f"{lit[:60]}")
    for f in findings:
        print(f)
    print(f"layout: {len(findings)} finding(s) in {', '.join(sorted(ALLOWED))}")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
