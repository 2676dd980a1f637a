"""python -m data_gen: the same as `poppet dataset` (kept for existing scripts)."""

import sys

from poppet.cli import main

if __name__ == "__main__":
    raise SystemExit(main(["dataset", *sys.argv[1:]]))
