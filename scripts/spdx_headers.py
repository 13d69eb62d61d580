#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Every source file of Furrow states its licence in an SPDX line (https://spdx.dev/ids/).

  scripts/spdx_headers.py [ROOT]          list the files without one; exit 1 if there are any
  scripts/spdx_headers.py --fix [ROOT]    add the line where it is missing

Source files are C++ (.cpp .hpp .h .c), CMake (CMakeLists.txt, .cmake), Python (.py) and shell
(.sh, setup.sh, .ci/run) below ROOT, outside build folders and third-party or generated data
(fuzz corpora, test data). The line goes first, or right after a `#!` line. The ctest
`licence.spdx_headers` runs the check, so a new file without the line fails the tests.
"""
import os
import sys

LICENCE = "Apache-2.0"
TAG = "SPDX-License-Identifier:"
SKIP_DIRS = {".git", "fuzz_corpus", "node_modules", "__pycache__"}
SLASH = (".cpp", ".hpp", ".h", ".c")
HASH = (".cmake", ".py", ".sh")
HASH_NAMES = {"CMakeLists.txt", "setup.sh"}


def comment_for(rel):
    name = os.path.basename(rel)
    if name.endswith(SLASH):
        return "// "
    if name.endswith(HASH) or name in HASH_NAMES or rel == os.path.join(".ci", "run"):
        return "# "
    return None


def sources(root):
    for d, dirs, files in os.walk(root):
        rel_dir = os.path.relpath(d, root)
        dirs[:] = sorted(x for x in dirs if x not in SKIP_DIRS and not x.startswith("build")
                         and not (rel_dir == "." and x.startswith(".") and x != ".ci"))
        for f in sorted(files):
            rel = os.path.normpath(os.path.join(rel_dir, f))
            prefix = comment_for(rel)
            if prefix:
                yield rel, prefix


def has_tag(text):
    return any(TAG in line for line in text.splitlines()[:3])


def main(argv):
    fix = "--fix" in argv
    args = [a for a in argv if a != "--fix"]
    root = os.path.abspath(args[0] if args else os.path.join(os.path.dirname(__file__), ".."))
    missing = []
    for rel, prefix in sources(root):
        path = os.path.join(root, rel)
        with open(path, encoding="utf-8") as f:
            text = f.read()
        if has_tag(text):
            continue
        missing.append(rel)
        if fix:
            line = f"{prefix}{TAG} {LICENCE}\n"
            if text.startswith("#!"):
                first, _, rest = text.partition("\n")
                text = f"{first}\n{line}{rest}"
            else:
                text = line + text
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
    if fix:
        print(f"added the SPDX line to {len(missing)} files")
        return 0
    for rel in missing:
        print(f"{rel}: no '{TAG} {LICENCE}' line in its first three lines "
              f"(scripts/spdx_headers.py --fix adds it)")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
