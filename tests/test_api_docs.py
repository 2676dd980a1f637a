"""Every entry of the API reference (docs/api.md) is documented in numpydoc form: its
parameters (each one of its signature), what it returns and, for a function, an example;
a class's public methods the same. A name added to the page without them fails here."""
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
