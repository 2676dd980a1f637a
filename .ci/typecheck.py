"""`make typecheck`: mypy over the packages against the baseline of known errors
(.ci/mypy-baseline.txt: errors per file). It fails when a file has more errors than its
baseline, or errors where the baseline has none; the baseline only shrinks
(`--update` rewrites it after a fix). The modules pyproject.toml puts under the --strict
flags ([[tool.mypy.overrides]]: all of rom) must have no error at all."""

import re
import subprocess
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ROOT / ".ci" / "mypy-baseline.txt"
PACKAGES = ["rom", "data_gen", "training", "studies", "poppet"]


def counts() -> Counter:
    r = subprocess.run([sys.executable, "-m", "mypy", *PACKAGES, "--ignore-missing-imports",
                        "--no-error-summary"], cwd=ROOT, capture_output=True, text=True)
    if r.returncode not in (0, 1) or r.stderr.strip():  # mypy itself failed: no counts
        raise SystemExit(f"mypy did not run (exit {r.returncode}): {r.stderr.strip()[-2000:]}")
    found = Counter()
    for line in r.stdout.splitlines():
        m = re.match(r"^([\w/.]+\.py):\d+: error:", line)
        if m:
            found[m.group(1)] += 1
    return found


def strict_modules() -> list[str]:
    """The files of the modules under the strict flags in pyproject.toml."""
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    files = []
    for o in cfg.get("tool", {}).get("mypy", {}).get("overrides", []):
        if o.get("disallow_untyped_defs"):
            for m in o["module"]:
                if m.endswith(".*"):  # a package's every module
                    files += [str(f.relative_to(ROOT)) for f in
                              sorted((ROOT / m[:-2].replace(".", "/")).rglob("*.py"))]
                    continue
                path = ROOT / (m.replace(".", "/") + ".py")
                files.append(str((path if path.exists() else ROOT / m.replace(".", "/")
                                  / "__init__.py").relative_to(ROOT)))
    return sorted(set(files))


def main() -> int:
    now = counts()
    strict = strict_modules()
    dirty = {f: now[f] for f in strict if now.get(f)}
    print(f"strict: {len(strict)} modules, {sum(dirty.values())} errors")
    if dirty:
        print(f"errors in the strict modules (none allowed): {dirty}")
        return 1
    if "--update" in sys.argv:
        old = dict(line.split() for line in BASELINE.read_text().splitlines() if line) \
            if BASELINE.exists() else {}
        grew = {f: n for f, n in now.items() if n > int(old.get(f, 0))} if old else {}
        if grew:
            print(f"refused: --update would grow the baseline: {grew}")
            return 1
        BASELINE.write_text("".join(f"{f} {n}\n" for f, n in sorted(now.items())))
        print(f"baseline: {sum(now.values())} errors in {len(now)} files")
        return 0
    base = {f: int(n) for f, n in (line.split() for line in BASELINE.read_text().splitlines()
                                   if line)}
    worse = {f: (n, base.get(f, 0)) for f, n in now.items() if n > base.get(f, 0)}
    print(f"mypy: {sum(now.values())} errors in {len(now)} files; baseline "
          f"{sum(base.values())} in {len(base)}")
    if worse:
        print("more errors than the baseline (file: now, baseline):")
        for f, (n, b) in sorted(worse.items()):
            print(f"  {f}: {n}, {b}")
        return 1
    fixed = sum(base.values()) - sum(now.values())
    if fixed > 0:
        print(f"{fixed} fewer than the baseline: run `python .ci/typecheck.py --update`")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
