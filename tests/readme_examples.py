#!/usr/bin/env python3
"""Keeps the README's examples runnable (issue 27).

Every `rigcast ...` command in the README's indented code blocks (backslash continuations
joined) is either run, in order, in a temporary folder holding a copy of samples/, and must exit
0; or it has placeholders (a word in capitals such as CHAR or OUT.glb, `<...>`, `[...]`, `...`,
`$VARIABLE`, or a file that neither samples/ nor an earlier example provides), and then the
README must say so within the five lines above its block (the word "placeholder").
Usage: readme_examples.py README RIGCAST_EXE
"""
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile


def blocks(lines):
    """(first line number, text) of each indented code block, continuations joined."""
    out, cur, start = [], [], 0
    for i, line in enumerate(lines + [""]):
        if line.startswith("    ") and line.strip():
            if not cur:
                start = i
            cur.append(line[4:])
        elif cur and not line.strip() and i + 1 < len(lines) and lines[i + 1].startswith("    "):
            cur.append("")
        elif cur:
            out.append((start, "\n".join(cur).replace("\\\n", " ")))
            cur = []
    return out


PLACEHOLDER = re.compile(r"<[^>]*>|\[[^\]]*\]|\.\.\.|\$\w|\b[A-Z][A-Z0-9_]{2,}\b")


def files_named(argv):
    """Arguments that look like input files (a path with an extension, not an option value
    that is a regex or a list)."""
    return [a.split("=", 1)[-1] for a in argv
            if re.search(r"\.(c3d|trc|csv|glb|gltf|json|f32|fbx|obj)$", a) and "|" not in a]


def main():
    readme, exe = sys.argv[1], os.path.abspath(sys.argv[2])
    lines = open(readme, encoding="utf-8").read().split("\n")
    source = os.path.dirname(os.path.abspath(readme))
    work = tempfile.mkdtemp(prefix="rigcast_readme_")
    failures, ran, placeholders = [], 0, 0
    try:
        shutil.copytree(os.path.join(source, "samples"), os.path.join(work, "samples"))
        for start, text in blocks(lines):
            for command in text.split("\n"):
                command = command.strip()
                if not command.startswith("rigcast ") or command.startswith("rigcast: "):
                    continue
                argv = shlex.split(command.split(" > ")[0])[1:]
                outputs = set()
                if "--out" in argv and argv.index("--out") + 1 < len(argv):
                    outputs.add(argv[argv.index("--out") + 1])
                if argv[:1] == ["convert"] and len(argv) >= 3:
                    outputs.add(argv[2])  # convert IN OUT
                missing = [f for f in files_named(argv)
                           if f not in outputs and not os.path.exists(os.path.join(work, f))]
                if PLACEHOLDER.search(command.replace("rigcast", "")) or missing:
                    placeholders += 1
                    above = " ".join(lines[max(0, start - 6):start]).lower()
                    if "placeholder" not in above:
                        failures.append("README line %d: `%s` has placeholders (%s) and the text "
                                        "above it does not say so"
                                        % (start + 1, command[:80],
                                           ", ".join(missing) or
                                           PLACEHOLDER.search(command.replace("rigcast", ""))
                                           .group(0)))
                    continue
                ran += 1
                out = command.split(" > ")[1].strip() if " > " in command else None
                with open(os.path.join(work, out) if out else os.devnull, "wb") as f:
                    p = subprocess.run([exe] + argv, cwd=work, stdout=f, stderr=subprocess.PIPE,
                                       timeout=300)
                if p.returncode != 0:
                    failures.append("README line %d: `%s` exited %d: %s"
                                    % (start + 1, command[:80], p.returncode,
                                       p.stderr.decode("utf-8", "replace").strip()[-300:]))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print("readme_examples: %d run, %d with placeholders" % (ran, placeholders))
    for f in failures:
        print("FAIL: " + f)
    return 1 if failures or ran == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
