#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Every example a reader copies must work (issue 18 item 6).

Checks, with the built `furrow`:
  1. every ```yaml block in docs/*.md and README.md that is a whole graph (top-level `nodes:`)
     passes `furrow check`;
  2. every ```yaml block that is a list of node entries (`- id: ... type: ...`) is wrapped into a
     graph and checked: unknown types, unknown parameters, bad values and unknown ports are
     errors; only wiring to nodes the snippet leaves out and unconnected inputs are tolerated;
  3. the `Example:` that `furrow nodes TYPE` prints for every node type, the same way;
  4. every shell line `furrow run|check|dot|freeze graphs/X.yaml [--var ..] [--set ..]` in the
     docs is run as `furrow check` with the same graph options (a `--set` that names an unknown
     parameter, a `--var` the graph does not use, a graph that does not exist are caught).

A block preceded by `<!-- docs-check: skip REASON -->` is left out (say why in REASON).
Usage: check_docs.py FURROW_BIN SOURCE_DIR
"""
import os
import re
import shlex
import subprocess
import sys
import tempfile

FURROW, SRC = sys.argv[1], sys.argv[2]
# Errors a snippet may leave: it shows one node, its neighbours are elsewhere.
SNIPPET_TOLERATED = ("is wired to missing node", "missing required input", "no node reads",
                     "is not connected", "has none of its inputs connected")

failures = []
checked = 0


def run_check(path, extra=(), cwd=SRC):
    p = subprocess.run([FURROW, "check", path, *extra], cwd=cwd, capture_output=True, text=True)
    return p.returncode, (p.stdout + p.stderr)


def error_lines(output):
    return [l for l in output.splitlines() if ": error: " in l or l.startswith("furrow: ")]


def doc_files():
    docs = os.path.join(SRC, "docs")
    files = [os.path.join(docs, f) for f in sorted(os.listdir(docs)) if f.endswith(".md")]
    return files + [os.path.join(SRC, "README.md")]


def blocks(path):
    text = open(path, encoding="utf-8").read()
    for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.S | re.M):
        line = text.count("\n", 0, m.start()) + 1
        before = text[:m.start()].rstrip().splitlines()[-1:] or [""]
        skip = "docs-check: skip" in before[0]
        yield m.group(1), m.group(2), line, skip


def check_snippet(entries_yaml, where):
    """entries_yaml: YAML text of node entries (a list). Wrap into a graph and check."""
    global checked
    body = "\n".join("  " + l for l in entries_yaml.rstrip().splitlines())
    # The graph around a snippet defines its variables (${dataset}, ${out}).
    names = sorted(set(re.findall(r"\$\{(\w+)\}", entries_yaml)))
    head = ("vars:\n" + "".join(f"  {n}: {tmpdir}/{n}\n" for n in names)) if names else ""
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False, dir=tmpdir) as f:
        f.write(head + "nodes:\n" + body + "\n")
        name = f.name
    rc, out = run_check(name)
    bad = [l for l in error_lines(out) if not any(t in l for t in SNIPPET_TOLERATED)]
    checked += 1
    if bad:
        failures.append(f"{where}: node snippet fails furrow check:\n    " + "\n    ".join(bad))


def dedent_list(body):
    lines = body.splitlines()
    indents = [len(l) - len(l.lstrip()) for l in lines if l.strip().startswith("- id:")]
    cut = min(indents) if indents else 0
    return "\n".join(l[cut:] if len(l) >= cut else l.strip() for l in lines)


tmpdir = tempfile.mkdtemp(prefix="furrow_docs_check_")
GRAPH_CMD = re.compile(r"furrow\s+(run|check|dot|freeze)\s+(\S+\.yaml)(.*)")

for path in doc_files():
    rel = os.path.relpath(path, SRC)
    for lang, body, line, skip in blocks(path):
        where = f"{rel}:{line}"
        if skip:
            continue
        if lang == "yaml" and re.search(r"^nodes:", body, re.M):
            with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False, dir=tmpdir) as f:
                f.write(body)
                name = f.name
            rc, out = run_check(name)
            checked += 1
            if rc != 0:
                failures.append(f"{where}: graph example fails furrow check:\n    " +
                                "\n    ".join(error_lines(out) or out.splitlines()[-5:]))
        elif lang == "yaml" and re.search(r"^\s*- id:", body, re.M) and "type:" in body:
            check_snippet(dedent_list(body), where)
        elif lang in ("", "sh", "bash"):
            # Join continuation lines, then look for graph commands.
            text = re.sub(r"\\\n\s*", " ", body)
            for cmd in text.splitlines():
                m = GRAPH_CMD.search(cmd.split("#")[0] if " #" in cmd else cmd)
                if not m:
                    continue
                graph = m.group(2)
                for prefix in ("/usr/share/furrow/", "$SRC/"):
                    graph = graph.replace(prefix, "")
                if not graph.startswith("graphs/") or "*" in graph or "$" in graph:
                    continue  # a user's file (G.yaml) or a placeholder
                try:
                    args = shlex.split(m.group(3))
                except ValueError:
                    continue
                extra = []
                i = 0
                while i < len(args):
                    a = args[i]
                    if a in ("--var", "--set") and i + 1 < len(args):
                        extra += [a, args[i + 1]]
                        i += 2
                        continue
                    if a.startswith("--var=") or a.startswith("--set="):
                        extra.append(a)
                    if a in ("|", ">", "&&", ";"):
                        break
                    i += 1
                # Placeholder values (D, O, PATH) are fine for check: only names are checked.
                rc, out = run_check(graph, extra)
                checked += 1
                if rc != 0:
                    failures.append(f"{where}: `furrow check {graph} {' '.join(extra)}` fails:\n    " +
                                    "\n    ".join(error_lines(out) or out.splitlines()[-5:]))

# Every contract's example.
p = subprocess.run([FURROW, "nodes"], capture_output=True, text=True, check=True)
types = [l.split()[0] for l in p.stdout.splitlines() if l and not l.startswith(" ")]
for t in types:
    p = subprocess.run([FURROW, "nodes", t], capture_output=True, text=True)
    if p.returncode != 0:
        continue  # a specialised type (python.node) needs its parameters to describe itself
    if "Example:" not in p.stdout:
        continue
    example = p.stdout.split("Example:", 1)[1]
    lines = []
    for l in example.splitlines()[1:]:
        if not l.strip():
            break
        lines.append(l)
    check_snippet(dedent_list("\n".join(lines)), f"furrow nodes {t} (Example)")

print(f"docs check: {checked} examples checked, {len(failures)} failing")
for f in failures:
    print("FAIL", f)
sys.exit(1 if failures else 0)
