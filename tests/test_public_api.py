"""The public API as a contract: every module that declares `__all__` lists its public names,
with the signatures of its functions and of its classes' public methods, in
tests/public_api.txt. A change to that surface fails here until the snapshot is updated on
purpose: `UPDATE_API_SNAPSHOT=1 pytest tests/test_public_api.py` (and say so in the commit)."""

import importlib
import inspect
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SNAPSHOT = Path(__file__).with_name("public_api.txt")
PACKAGES = ("rom", "data_gen", "training", "studies", "poppet")


def _modules() -> list[str]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            if any(p.startswith("_") for p in parts) or "__all__" not in path.read_text():
                continue
            out.append(".".join(parts))
    return out


class _Default:
    """A default value as the snapshot shows it: its repr when short and stable, else its
    type (a frozenset's order, a function's address and a big table's repr are not)."""

    def __init__(self, value):
        self.value = value

    def __repr__(self) -> str:
        text = repr(self.value)
        simple = self.value is None or isinstance(self.value, (bool, int, float, str))
        if simple or (len(text) <= 80 and " at 0x" not in text
                      and not isinstance(self.value, (set, frozenset))):
            return text
        return f"<{type(self.value).__name__}>"


def _signature(obj) -> str:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return "(...)"
    params = [p.replace(default=_Default(p.default)) if p.default is not p.empty else p
              for p in sig.parameters.values()]
    return str(sig.replace(parameters=params))


def surface() -> list[str]:
    lines = []
    for name in _modules():
        mod = importlib.import_module(name)
        for attr in sorted(getattr(mod, "__all__", ())):
            obj = getattr(mod, attr)
            if inspect.isclass(obj):
                lines.append(f"{name}.{attr} class")
                for m, fn in sorted(vars(obj).items()):
                    if m.startswith("_") and m != "__init__":
                        continue
                    if isinstance(fn, (staticmethod, classmethod)):
                        fn = fn.__func__
                    if inspect.isfunction(fn):
                        lines.append(f"{name}.{attr}.{m}{_signature(fn)}")
            elif callable(obj):
                lines.append(f"{name}.{attr}{_signature(obj)}")
            else:
                lines.append(f"{name}.{attr} = {type(obj).__name__}")
    return lines


def test_the_public_surface_is_the_snapshot():
    now = surface()
    if os.environ.get("UPDATE_API_SNAPSHOT"):
        SNAPSHOT.write_text("\n".join(now) + "\n")
    old = SNAPSHOT.read_text().splitlines()
    added = sorted(set(now) - set(old))
    removed = sorted(set(old) - set(now))
    assert not added and not removed, (
        "the public API changed; if on purpose, run UPDATE_API_SNAPSHOT=1 pytest "
        f"tests/test_public_api.py and say so.\nadded: {added[:20]}\nremoved: {removed[:20]}")


def test_every_name_in_all_exists():
    for name in _modules():
        mod = importlib.import_module(name)
        missing = [a for a in getattr(mod, "__all__", ()) if not hasattr(mod, a)]
        assert not missing, f"{name}.__all__ lists {missing}, which it does not define"
