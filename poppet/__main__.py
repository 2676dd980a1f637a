"""python -m poppet: the same as the `poppet` command."""
from poppet.cli import main

raise SystemExit(main())
