"""Counts of the Python side's structure at a git revision (docs/python.md, "Architecture").

    python3 scripts/arch_counts.py [REV]        # default: the working tree

Thermo-log parsers: files under python/, tests/, bench/ and studies/ that match the
thermo layout themselves (a ``Loop time`` line). Dump parsers: files that
match a dump frame header (``ITEM: TIMESTEP``/``ATOMS``/``ENTRIES``).
runner.json readers: files that name ``runner.json`` in code, the runner
(its writer) left out. Largest module and function: lines of
python/ljbreak/*.py, and of one function or class body there (ast).
"""

import ast
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def files(rev):
    if rev is None:
        out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "python", "tests",
                              "bench", "studies"], cwd=REPO, capture_output=True, text=True, check=True).stdout
        return {p: (REPO / p).read_text(errors="replace") for p in out.split()
                if p.endswith(".py") and (REPO / p).is_file()}
    out = subprocess.run(["git", "ls-tree", "-r", "--name-only", rev, "python", "tests", "bench", "studies"],
                         cwd=REPO, capture_output=True, text=True, check=True).stdout
    return {p: subprocess.run(["git", "show", f"{rev}:{p}"], cwd=REPO, capture_output=True,
                              text=True).stdout for p in out.split() if p.endswith(".py")}


def code_of(text):
    """The text without comments and docstrings (a format named only in prose is not parsed)."""
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return text
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(getattr(body[0], "value", None), ast.Constant) \
                and isinstance(body[0].value.value, str):
            body[0].value.value = ""
    return ast.unparse(tree)


def main(rev=None):
    texts = files(rev)
    code = {p: code_of(t) for p, t in texts.items()}
    gpu = re.compile(r"tests/test_gpu|bench/gpu")     # another flavour's own files
    mine = {p: c for p, c in code.items() if not gpu.search(p)}
    logs = sorted(p for p, c in mine.items() if "Loop time" in c)
    dumps = sorted(p for p, c in mine.items() if re.search(r"ITEM: (TIMESTEP|ATOMS|ENTRIES)", c))
    runner = sorted(p for p, c in mine.items() if "runner.json" in c
                    and not p.endswith("ljbreak/runner.py"))
    package = {p: t for p, t in texts.items() if p.startswith("python/ljbreak/")}
    modules = sorted(((t.count("\n"), p) for p, t in package.items()), reverse=True)
    funcs = []
    for p, t in package.items():
        for node in ast.walk(ast.parse(t)):
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                funcs.append((node.end_lineno - node.lineno + 1, f"{p}:{node.name}",
                              isinstance(node, ast.ClassDef)))
    funcs.sort(reverse=True)
    print(f"revision: {rev or 'working tree'}")
    print(f"thermo-log parsers: {len(logs)}  {' '.join(logs)}")
    print(f"dump parsers: {len(dumps)}  {' '.join(dumps)}")
    print(f"runner.json readers: {len(runner)}  {' '.join(runner)}")
    print(f"largest module: {modules[0][0]} lines  {modules[0][1]}")
    cls = next(f for f in funcs if f[2])
    fn = next(f for f in funcs if not f[2])
    print(f"largest class: {cls[0]} lines  {cls[1]}")
    print(f"largest function: {fn[0]} lines  {fn[1]}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
