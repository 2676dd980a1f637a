"""python -m training {train,search,nightly}: the same as `poppet train|search|nightly`
(kept for existing scripts)."""

import sys

from poppet.cli import main

if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
