"""The lowest allowed version of every direct dependency, from pyproject.toml, as pip
constraints (`name==floor`), for `make test-floor`. torch is left out: its floor's wheel on
PyPI is a multi-gigabyte CUDA build; the job takes the CPU wheel on this disk (2.13.0), the
range's top."""

import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = {"torch"}


def floors() -> list[str]:
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    out = []
    for dep in deps:
        m = re.match(r"^\s*([A-Za-z0-9_.-]+)(\[[^\]]*\])?\s*>=\s*([0-9][^,;\s]*)", dep)
        if not m:
            sys.exit(f"no floor (>=) in the dependency {dep!r}: give it one")
        name, extras, floor = m.group(1), m.group(2) or "", m.group(3)
        if name.lower() in SKIP:
            continue
        out.append(f"{name}=={floor}")
        if name.lower() == "dask" and "distributed" in extras:
            out.append(f"distributed=={floor}")  # released in step with dask
    return out


def installed() -> str:
    """The versions this interpreter has of every direct dependency (what the job ran on)."""
    from importlib.metadata import version

    names = [f.split("==")[0] for f in floors()] + ["torch"]
    return "installed: " + ", ".join(f"{n} {version(n)}" for n in names)


if __name__ == "__main__":
    print(installed() if "--installed" in sys.argv else "\n".join(floors()))
