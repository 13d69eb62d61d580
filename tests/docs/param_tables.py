#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The parameter tables in docs/ are generated from the node contracts (issue 18 item 1).

A table is a marked region of a docs/*.md page:

    <!-- params: vo.klt -->
    ...the output of `furrow nodes --markdown vo.klt`...
    <!-- /params -->

Check (the ctest docs.param_tables): every region equals what the contract prints now, names a
node type that exists, and every node type of the build's plugins has exactly one region, so a
parameter added, renamed, re-defaulted or re-documented in code without the docs fails.
Regenerate the tables after changing a contract:

    tests/docs/param_tables.py build/bin/furrow . --write

Usage: param_tables.py FURROW_BIN SOURCE_DIR [--write]
"""
import os
import re
import subprocess
import sys

REGION = re.compile(r"(<!-- params: ([\w.]+) -->\n)(.*?)(<!-- /params -->)", re.S)


def furrow_markdown(furrow, types):
    p = subprocess.run([furrow, "nodes", "--markdown", *types], capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"furrow nodes --markdown failed ({p.returncode}):\n{p.stderr}")
    return p.stdout


def main():
    if len(sys.argv) not in (3, 4) or (len(sys.argv) == 4 and sys.argv[3] != "--write"):
        sys.exit(__doc__)
    furrow, src = sys.argv[1], sys.argv[2]
    write = len(sys.argv) == 4
    # Every type's table at once: "### `type`\n\n<table>\n" per type.
    everything = furrow_markdown(furrow, [])
    tables = {}
    for m in re.finditer(r"^### `([\w.]+)`\n\n(.*?)(?=^### `|\Z)", everything, re.S | re.M):
        tables[m.group(1)] = m.group(2).rstrip("\n") + "\n"
    if not tables:
        sys.exit("furrow nodes --markdown printed no node types (no plugins on the path?)")

    failures, seen = [], {}
    docs = os.path.join(src, "docs")
    for name in sorted(os.listdir(docs)):
        if not name.endswith(".md"):
            continue
        path = os.path.join(docs, name)
        text = open(path, encoding="utf-8").read()

        def replace(m):
            where = f"docs/{name}:{text.count(chr(10), 0, m.start()) + 1}"
            t = m.group(2)
            if t not in tables:
                failures.append(f"{where}: params region for unknown node type '{t}'")
                return m.group(0)
            if t in seen:
                failures.append(f"{where}: second params region for '{t}' (first: {seen[t]})")
            seen.setdefault(t, where)
            if m.group(3) != tables[t]:
                if not write:
                    failures.append(f"{where}: the parameter table of '{t}' differs from its "
                                    f"contract (regenerate: tests/docs/param_tables.py "
                                    f"build/bin/furrow . --write)")
                return m.group(1) + tables[t] + m.group(4)
            return m.group(0)

        new = REGION.sub(replace, text)
        if write and new != text:
            open(path, "w", encoding="utf-8").write(new)
            print(f"rewrote docs/{name}")
    for t in sorted(set(tables) - set(seen)):
        failures.append(f"node type '{t}' has no parameter table in docs/ "
                        f"(add '<!-- params: {t} -->' + '<!-- /params -->' to its area's page)")
    for f in failures:
        print(f)
    print(f"{len(seen)} parameter tables checked, {len(failures)} problem(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
