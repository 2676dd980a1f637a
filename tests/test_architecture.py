"""The house: the import graph of the packages (every import, lazy ones inside functions
too) has no circles, and arrows point down the floors; modules and folders stay small.

    python tests/test_architecture.py      # draws docs/import_graph.png

Floors, bottom up: base (rom.errors, rom.artifacts, rom.console, rom.status, rom.config) <
rom.physics < rom.solvers < the rom face (design, batch, evaluation, ...) < rom.surrogate <
data_gen < training < studies < poppet. The only upward arrows allowed are listed in
ALLOWED_UP: the `rom.Workbench` re-export and the `python -m` shims."""
from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rom", "data_gen", "training", "studies", "poppet")
BASE = ("rom.errors", "rom.artifacts", "rom.console", "rom.status", "rom.config")
FLOORS = [BASE, ("rom.physics",), ("rom.solvers",), ("rom",), ("rom.surrogate",),
          ("data_gen",), ("training",), ("studies",), ("poppet",)]
ALLOWED_UP = {("rom", "studies.workbench"),  # `from rom import Workbench`, one lazy re-export
              ("data_gen.__main__", "poppet.cli"), ("training.__main__", "poppet.cli")}
MAX_LINES, MAX_MODULES = 400, 12


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out[".".join(parts)] = path
    return out


def _resolve(name: str, mods) -> str | None:
    """The module an imported dotted name lives in (a module, or its parent package)."""
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def _type_only(tree: ast.AST) -> set[int]:
    """The ids of the nodes under `if TYPE_CHECKING:`: imports for annotations only, which
    never run."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


def import_graph(type_only: bool = True) -> dict[str, set[str]]:
    """module -> the modules it imports; type_only=False leaves out the imports under
    `if TYPE_CHECKING:` (they name a type, and cannot make an import circle)."""
    mods = modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        is_pkg = path.name == "__init__.py"
        tree = ast.parse(path.read_text())
        skip = set() if type_only else _type_only(tree)
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = mod.split(".")[:len(mod.split(".")) - node.level + (1 if is_pkg
                                                                               else 0)]
                    prefix = ".".join(base + ([node.module] if node.module else []))
                else:
                    prefix = node.module or ""
                names = [f"{prefix}.{a.name}" for a in node.names]
                if not all(n in mods for n in names):  # names from the package itself
                    names.append(prefix)
            for n in names:
                target = _resolve(n, mods)
                if target and target != mod and target.split(".")[0] in PACKAGES:
                    graph[mod].add(target)
    return graph


def floor(mod: str) -> int:
    best, level = -1, -1
    for i, prefixes in enumerate(FLOORS):
        for p in prefixes:
            if (mod == p or mod.startswith(p + ".")) and len(p) > best:
                best, level = len(p), i
    return level


def cycles(graph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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

    import sys

    sys.setrecursionlimit(10_000)
    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_import_graph_has_no_circles():
    """(The allowed upward arrows are taken out first: the lazy re-export of Workbench from
    rom and the shims are the documented exceptions. An import for annotations only, under
    `if TYPE_CHECKING:`, may close a circle; it may not point up a floor.)"""
    graph = {a: {b for b in ts if (a, b) not in ALLOWED_UP}
             for a, ts in import_graph(type_only=False).items()}
    assert cycles(graph) == []


def test_arrows_point_down_the_floors():
    up = sorted((a, b) for a, targets in import_graph().items() for b in targets
                if floor(b) > floor(a) and (a, b) not in ALLOWED_UP)
    assert up == [], f"upward imports: {up}"


def test_the_physics_floor_knows_nothing_of_a_design():
    graph = import_graph()
    for mod, targets in graph.items():
        if mod.startswith("rom.physics"):
            bad = {t for t in targets if floor(t) > floor(mod)}
            assert not bad, f"{mod} reaches up to {bad}"


def docstrings(text: str) -> list[tuple[int, int]]:
    """The (first, last) line numbers of the module's, classes' and functions' docstrings."""
    out = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.append((body[0].lineno, body[0].end_lineno or body[0].lineno))
    return out


def code_lines(text: str) -> list[str]:
    """A module's lines less its docstrings: its code and comments. The API contract asks
    for a numpydoc docstring on every public name; documentation is not what the size limit
    (MAX_LINES) or the poppet-name count is about."""
    spans = docstrings(text)
    return [line for i, line in enumerate(text.splitlines(), 1)
            if not any(a <= i <= b for a, b in spans)]


def sized_lines(path: Path) -> int:
    """The size the MAX_LINES limit is about: the module's lines, docstrings aside."""
    return len(code_lines(path.read_text()))


def test_the_size_leaves_out_docstrings_only(tmp_path):
    body = "def f(x):\n    \"\"\"One line.\n\n    Parameters\n    ----------\n    x : int\n" \
           "        A number.\n    \"\"\"\n    # a comment\n\n    return x\n"
    (tmp_path / "m.py").write_text(body)
    assert len(body.splitlines()) == 11 and sized_lines(tmp_path / "m.py") == 4


def test_modules_and_folders_stay_small():
    long = {str(p.relative_to(ROOT)): n for p in modules().values()
            if (n := sized_lines(p)) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines (docstrings aside): {long}"
    folders: dict[Path, int] = {}
    for p in modules().values():
        folders[p.parent] = folders.get(p.parent, 0) + 1
    crowded = {str(f.relative_to(ROOT)): n for f, n in folders.items() if n > MAX_MODULES}
    assert not crowded, f"folders of more than {MAX_MODULES} modules: {crowded}"


def draw(path: Path) -> None:
    """The package-level graph, one row per floor."""
    from matplotlib.figure import Figure

    graph = import_graph()

    def group(m: str) -> str:
        parts = m.split(".")
        if parts[0] == "rom" and len(parts) > 1 and parts[1] in ("physics", "solvers",
                                                                 "surrogate", "config"):
            return ".".join(parts[:2])
        if parts[0] == "rom":
            return "rom.base" if m in BASE else "rom (face)"
        return ".".join(parts[:2]) if parts[0] == "studies" and len(parts) > 1 else parts[0]

    def g_floor(g: str) -> int:
        return {"rom.base": 0, "rom.config": 0, "rom (face)": 3}.get(g, floor(g))

    edges = {(group(a), group(b)) for a, ts in graph.items() for b in ts
             if group(a) != group(b)}
    nodes = sorted({n for e in edges for n in e} | {group(m) for m in graph}, key=g_floor)
    rows: dict[int, list[str]] = {}
    for n in nodes:
        rows.setdefault(g_floor(n), []).append(n)
    pos = {n: ((i + 1) / (len(r) + 1), f + (0.25 * (1 if i % 2 else -1) if len(r) > 6 else 0))
           for f, r in rows.items() for i, n in enumerate(r)}
    fig = Figure(figsize=(12, 9), layout="constrained")
    ax = fig.subplots()
    for a, b in sorted(edges):
        (x0, y0), (x1, y1) = pos[a], pos[b]
        up = g_floor(b) > g_floor(a)
        ax.annotate("", (x1, y1), (x0, y0), arrowprops=dict(
            arrowstyle="->", color="red" if up else "0.6", lw=1.4 if up else 0.5,
            shrinkA=14, shrinkB=14, connectionstyle="arc3,rad=0.05"))
    for n, (x, y) in pos.items():
        ax.text(x, y, n, ha="center", va="center", fontsize=8,
                bbox=dict(boxstyle="round", fc="white", ec="0.3"))
    ax.set(ylim=(-0.6, max(rows) + 0.6), xlim=(0, 1), yticks=range(max(rows) + 1),
           yticklabels=["base", "rom.physics", "rom.solvers", "rom face", "rom.surrogate",
                        "data_gen", "training", "studies", "poppet"][:max(rows) + 1])
    ax.set_xticks([])
    ax.set_title("import graph of the packages (every import, lazy ones too): grey arrows "
                 "point down; red ones (allowed: the Workbench re-export, the python -m "
                 "shims) point up", fontsize=9)
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    out = ROOT / "docs" / "import_graph.png"
    draw(out)
    print(f"{out}; cycles: {cycles(import_graph())}")


# The poppet's own design-field names (those the dsrv valve does not share) written out in
# the code of modules outside the poppet's packages (docstrings aside: an example may use a
# poppet design). The seam moves them into the poppet's valve type; the count only shrinks
# (lower it when a change takes names out).
POPPET_NAME_CEILING = 118


def test_the_poppet_specific_names_outside_the_poppet_do_not_grow():

    from rom.design import FIELDS
    from rom.valves.dsrv.design import FIELDS as DSRV_FIELDS

    shared = {f.name for f in DSRV_FIELDS}
    pat = re.compile(r"\b(" + "|".join(f.name for f in FIELDS if f.name not in shared)
                     + r")\b")
    own = ("rom/physics/", "rom/valves/poppet", "rom/design.py", "rom/export/")
    count = {}
    for path in ROOT.glob("*/**/*.py"):
        rel = path.relative_to(ROOT).as_posix()
        if rel.split("/")[0] in PACKAGES and not rel.startswith(own):
            if k := len(pat.findall("\n".join(code_lines(path.read_text())))):
                count[rel] = k
    total = sum(count.values())
    worst = sorted(count.items(), key=lambda kv: -kv[1])[:5]
    assert total <= POPPET_NAME_CEILING, (
        f"{total} poppet-only field names outside the poppet's modules (ceiling "
        f"{POPPET_NAME_CEILING}); the most: {worst}")
