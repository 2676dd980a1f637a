"""Every entry of the API reference (docs/api.md) is documented in numpydoc form: its
parameters (each one of its signature), what it returns and, for a function, an example;
a class's public methods the same. A name added to the page without them fails here.

Past the page, every public definition (each function and class in a module's `__all__`,
and their public methods) is held to the same form: a new public name must come documented.
"""
import importlib
import inspect
import re
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parents[1] / "docs" / "api.md"
ENTRIES = re.findall(r"^::: ([\w.]+)$", PAGE.read_text(), flags=re.M)


def resolve(path: str):
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


def section(doc: str, title: str) -> str | None:
    m = re.search(rf"^{title}\n-{{{len(title)}}}\n(.*?)(?=^\w[\w ]*\n-+\n|\Z)", doc,
                  flags=re.M | re.S)
    return m.group(1) if m else None


def problems(obj, name: str, example: bool = True) -> list[str]:
    doc = inspect.getdoc(obj) or ""
    out = []
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        sig = None
    params = [p for p in (sig.parameters.values() if sig else [])
              if p.name not in ("self", "cls")]
    if params:
        text = section(doc, "Parameters") or ""
        if inspect.isclass(obj) and getattr(obj, "_is_protocol", False):
            params = []  # a Protocol: no constructor of its own
        if inspect.isclass(obj):  # a data class documents its fields as attributes
            text += section(doc, "Attributes") or ""
        if not text:
            out.append(f"{name}: no Parameters section")
        elif re.search(r"^\*\*\w+", text, flags=re.M):
            params = []  # '**fields': every field by name (a Design)
        for p in params:
            star = "**" if p.kind is p.VAR_KEYWORD else "*" if p.kind is p.VAR_POSITIONAL \
                else ""
            if not re.search(rf"(^|[ ,]){re.escape(star + p.name)}\b", text, flags=re.M):
                out.append(f"{name}: parameter {star}{p.name} is not documented")
    if inspect.isfunction(obj) and sig is not None \
            and sig.return_annotation not in (None, "None"):
        if section(doc, "Returns") is None:
            out.append(f"{name}: no Returns section")
        if example and section(doc, "Examples") is None:
            out.append(f"{name}: no Examples section")
    return out


def test_the_page_lists_entries():
    assert len(ENTRIES) >= 25


@pytest.mark.parametrize("entry", ENTRIES)
def test_each_entry_is_numpydoc(entry):
    obj = resolve(entry)
    found = problems(obj, entry)
    if inspect.isclass(obj):
        for key, member in vars(obj).items():
            if isinstance(member, (classmethod, staticmethod)):
                member = member.__func__
            if key.startswith("_") or not inspect.isfunction(member):
                continue
            found += problems(member, f"{entry}.{key}", example=False)
    assert not found, "\n".join(found)


def test_classmethods_are_checked_too():
    class C:
        @classmethod
        def make(cls, x):
            """No sections."""

    member = vars(C)["make"].__func__
    assert "C.make: parameter x is not documented" in problems(member, "C.make", False)


def test_the_check_finds_what_is_missing():
    def bare(x, y=1):
        """No sections."""
        return x

    found = problems(bare, "bare")
    assert "bare: no Parameters section" in found
    assert "bare: parameter x is not documented" in found


def _members(key: str, obj) -> list[tuple[str, object, bool]]:
    """The definition and, for a class, its public methods: (name, object, needs an example)."""
    items = [(key, obj, True)]
    if inspect.isclass(obj):
        for k, member in vars(obj).items():
            if isinstance(member, (classmethod, staticmethod)):
                member = member.__func__
            if not k.startswith("_") and inspect.isfunction(member):
                items.append((f"{key}.{k}", member, False))
    return items


def public_definitions() -> dict[str, list[str]]:
    """Each public function, class and public method once, by the module that defines it:
    its name -> what its docstring lacks."""
    from test_public_api import PACKAGES, _modules

    out: dict[str, list[str]] = {}
    for module in _modules():
        mod = importlib.import_module(module)
        for attr in sorted(getattr(mod, "__all__", ())):
            obj = getattr(mod, attr)
            home = getattr(obj, "__module__", None) or module
            if not (inspect.isclass(obj) or inspect.isfunction(obj)) \
                    or home.split(".")[0] not in PACKAGES:
                continue
            key = f"{home}.{obj.__qualname__}"
            if key not in out:
                for name, member, example in _members(key, obj):
                    out[name] = problems(member, name, example=example)
    return out


def test_every_public_name_is_numpydoc():
    found = public_definitions()
    lacking = [p for name in sorted(found) for p in found[name]]
    assert not lacking, "public names without numpydoc:\n" + "\n".join(lacking)
    assert len(found) > 800  # the walk saw the whole surface
