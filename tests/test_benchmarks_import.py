"""Every benchmark script's imports resolve (a moved name fails here, not in `make bench`)."""
import ast
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.mark.parametrize("script", sorted(p.name for p in BENCH.glob("*.py")))
def test_benchmark_imports_resolve(script, monkeypatch):
    tree = ast.parse((BENCH / script).read_text())
    imports = ast.Module([n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))],
                         [])
    monkeypatch.setattr(sys, "path", [str(BENCH), *sys.path])
    exec(compile(imports, script, "exec"), {"__name__": "imports_only"})
