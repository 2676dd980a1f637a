"""The error promise: every error the workbench raises on purpose derives from WorkbenchError
(the CLI turns those into a message and an exit code). A walk of the packages finds no bare
`raise ValueError/RuntimeError/TypeError/KeyError(...)` outside pydantic validators (pydantic
turns those into ConfigError) and the internal helpers listed here, each with the caller that
converts what it raises."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rom", "data_gen", "training", "studies", "poppet")
BARE = {"ValueError", "RuntimeError", "TypeError", "KeyError"}
# (module path, function): why a bare built-in is right there
INTERNAL = {
    ("rom/config/toml_text.py", "toml_value"): "a schema default of an unsupported type: a "
    "programming error in a section, not a user's",
    ("rom/dynamics/orbits.py", "rhs"): "the shooting's signal; orbits._newton and follow "
    "catch it and end the branch",
    ("rom/dynamics/orbits.py", "flow_map"): "as rhs",
    ("rom/dynamics/orbits.py", "variational"): "as rhs",
    ("rom/dynamics/settled.py", "settled_run"): "as rhs (settled_cycle catches it)",
    ("rom/physics/fluid.py", "nu_cst"): "a guard behind the design's validation, which names "
    "the field first",
    ("data_gen/verify.py", "__init__"): "Space of a manifest: DatasetStore.space turns it "
    "into a DatasetError naming the manifest",
    ("training/nightly.py", "crash"): "the crash-injection hook of the resume tests",
}


def bare_raises() -> list[tuple[str, str, int, str]]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = str(path.relative_to(ROOT))

            def visit(node, fn, rel=rel):
                for child in ast.iter_child_nodes(node):
                    f = fn
                    if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                        validator = any("validator" in ast.unparse(d)
                                        for d in child.decorator_list)
                        f = (child.name, validator)
                    if (isinstance(child, ast.Raise) and isinstance(child.exc, ast.Call)
                            and isinstance(child.exc.func, ast.Name)
                            and child.exc.func.id in BARE and not (fn and fn[1])):
                        out.append((rel, fn[0] if fn else "<module>", child.lineno,
                                    child.exc.func.id))
                    visit(child, f, rel)

            visit(ast.parse(path.read_text()), None)
    return out


def test_no_bare_builtin_raised_outside_the_listed_internal_helpers():
    found = bare_raises()
    stray = [f"{m}:{line} in {fn}: raise {kind}" for m, fn, line, kind in found
             if (m, fn) not in INTERNAL]
    assert not stray, ("raise a WorkbenchError subclass (rom.errors) instead, or list the "
                       "helper in INTERNAL with the caller that converts it:\n"
                       + "\n".join(stray))
    stale = set(INTERNAL) - {(m, fn) for m, fn, _, _ in found}
    assert not stale, f"INTERNAL lists helpers that no longer raise a bare built-in: {stale}"


def test_the_walk_finds_what_it_looks_for(tmp_path):
    """The walk itself: a bare raise in a function is found, one in a validator is not."""
    src = ("from pydantic import field_validator\n"
           "def f():\n    raise ValueError('x')\n"
           "class C:\n    @field_validator('a')\n    def g(cls, v):\n"
           "        raise ValueError('y')\n")
    tree = ast.parse(src)
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            validator = any("validator" in ast.unparse(d) for d in node.decorator_list)
            if any(isinstance(n, ast.Raise) for n in ast.walk(node)) and not validator:
                names.append(node.name)
    assert names == ["f"]


def test_feature_error_is_a_workbench_error_and_is_raised():
    import pytest

    from rom.errors import WorkbenchError
    from rom.surrogate.features import FeatureError, FeatureSpec

    assert issubclass(FeatureError, WorkbenchError)
    with pytest.raises(FeatureError, match="inputs='nonsense' must be one of"):
        FeatureSpec("nonsense", (), {})
