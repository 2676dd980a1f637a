"""The `poppet` command: one entry point for dataset, train, search, nightly, paper, bench and
the inspection commands (`poppet --help`)."""
