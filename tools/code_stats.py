"""Size and structure figures of the swingdrive source: the largest modules and functions, the import cycles.

Run from the repository root: ``python tools/code_stats.py [--top N] [--json]``. It reads the source with
:mod:`ast` (nothing is imported), so it works on a broken tree too. Figures:

* module sizes in lines (the issue's target: none over 700);
* function sizes in lines, from ``def`` to the last line of its body, nested functions counted on their own
  and inside their parent (target: none over 120);
* the import graph between swingdrive modules, and its cycles (strongly connected components of more than
  one module). Two graphs are reported: imports at module level (a cycle there is an import-order hazard)
  and all imports, including those inside functions and imports by name (``importlib.import_module``
  with a module named in a string of the same module): a "lazy" import that hides a cycle still couples
  the two modules both ways.
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = "swingdrive"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def resolve(importer: str, is_pkg: bool, node, names: set) -> list[str]:
    """The swingdrive modules that an import node makes ``importer`` depend on.

    ``from pkg import sub`` depends on the module ``pkg.sub`` when that is a module, else on ``pkg``.
    ``importlib.import_module("literal")`` counts as an import (a lazy import by name is still one).
    A module's own parent packages are left out: Python imports them before the module in any case,
    so an edge to them is no cycle.
    """
    if isinstance(node, ast.Import):
        out = [a.name for a in node.names]
    elif isinstance(node, ast.ImportFrom):
        if node.level:
            base = importer.split(".")
            base = base if is_pkg else base[:-1]
            base = base[: len(base) - (node.level - 1)]
            mod = ".".join(base + ([node.module] if node.module else []))
        else:
            mod = node.module or ""
        subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in names]
        out = subs + ([mod] if len(subs) < len(node.names) else [])
    elif isinstance(node, ast.Call):  # importlib.import_module("...")
        out = [node.args[0].value]
    else:  # a string naming a module, in a module that imports by name (a table of lazy imports)
        out = [node.value]
    parents = {".".join(importer.split(".")[:k]) for k in range(1, importer.count(".") + 1)}
    return [m for m in out if (m == PACKAGE or m.startswith(PACKAGE + ".")) and m not in parents]


def is_import_module_call(node) -> bool:
    return (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and ((isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                 or (isinstance(node.func, ast.Name) and node.func.id == "import_module")))


def collect():
    modules, funcs, edges_top, edges_all = {}, [], {}, {}
    files = sorted((SRC / PACKAGE).rglob("*.py"))
    names = {module_name(f) for f in files}
    for f in files:
        name = module_name(f)
        text = f.read_text(encoding="utf-8")
        modules[name] = text.count("\n") + (0 if text.endswith("\n") else 1)
        tree = ast.parse(text)
        is_pkg = f.name == "__init__.py"
        # module level: statements of the module body, including inside if/try at top level
        def top_level(body):
            for n in body:
                if isinstance(n, (ast.Import, ast.ImportFrom)):
                    yield n
                elif isinstance(n, (ast.If, ast.Try)):
                    for sub in (n.body, getattr(n, "orelse", []), getattr(n, "finalbody", []),
                                *[h.body for h in getattr(n, "handlers", [])]):
                        yield from top_level(sub)
        top = {id(n) for n in top_level(tree.body)}
        by_name = any(is_import_module_call(n) or (isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
                                                   and n.func.attr == "import_module") for n in ast.walk(tree))
        for node in ast.walk(tree):
            if by_name and isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names:
                edges_all.setdefault(name, set()).update({t for t in resolve(name, is_pkg, node, names) if t != name})
            if isinstance(node, (ast.Import, ast.ImportFrom)) or is_import_module_call(node):
                if isinstance(node, ast.ImportFrom) and node.module == "__future__":
                    continue
                targets = {t for t in resolve(name, is_pkg, node, names) if t in names and t != name}
                edges_all.setdefault(name, set()).update(targets)
                if id(node) in top:
                    edges_top.setdefault(name, set()).update(targets)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                funcs.append((node.end_lineno - node.lineno + 1, f"{name}:{node.name}", node.lineno))
    return modules, funcs, edges_top, edges_all


def sccs(edges):
    """Tarjan's strongly connected components; returns those with more than one node."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]
    nodes = set(edges) | {t for ts in edges.values() for t in ts}
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return sorted(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=10, help="how many of the largest modules/functions to list")
    ap.add_argument("--json", action="store_true", help="machine-readable output")
    args = ap.parse_args(argv)
    modules, funcs, edges_top, edges_all = collect()
    mods = sorted(modules.items(), key=lambda kv: -kv[1])
    funcs.sort(reverse=True)
    cyc_top, cyc_all = sccs(edges_top), sccs(edges_all)
    # pairs: the shortest cycles (a imports b and b imports a), the easiest to read
    pairs = sorted({tuple(sorted((a, b))) for a, ts in edges_all.items() for b in ts if a in edges_all.get(b, ())})
    res = {
        "modules": len(modules), "lines": sum(modules.values()),
        "largest_modules": mods[: args.top],
        "modules_over_700": [m for m, n in mods if n > 700],
        "largest_functions": [(n, f, line) for n, f, line in funcs[: args.top]],
        "functions_over_120": [f for n, f, _ in funcs if n > 120],
        "cycles_module_level": cyc_top, "cycles_all_imports": cyc_all, "mutual_import_pairs": pairs,
    }
    if args.json:
        json.dump(res, sys.stdout, indent=1)
        print()
        return 0
    print(f"{res['modules']} modules, {res['lines']} lines")
    print("largest modules (lines): " + ", ".join(f"{m} {n}" for m, n in res["largest_modules"]))
    print(f"modules over 700 lines: {len(res['modules_over_700'])} {res['modules_over_700']}")
    print("largest functions (lines):")
    for n, f, line in res["largest_functions"]:
        print(f"  {n:5d}  {f} (line {line})")
    print(f"functions over 120 lines: {len(res['functions_over_120'])} {res['functions_over_120']}")
    print(f"import cycles, module-level imports: {len(cyc_top)}")
    for c in cyc_top:
        print("  " + " <-> ".join(c))
    print(f"import cycles, all imports (incl. inside functions): {len(cyc_all)}")
    for c in cyc_all:
        print(f"  {len(c)} modules: " + ", ".join(c))
    print(f"mutual import pairs (a imports b, b imports a): {len(pairs)}")
    for a, b in pairs:
        print(f"  {a} <-> {b}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
