"""python -m training {train,search,nightly}: stages that are not built yet."""

import sys

STAGES = {"train": "surrogates and registry (issue #5)",
          "search": "design search on the surrogate (issue #6)",
          "nightly": "nightly retraining (issue #7)"}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    stage = argv[0] if argv else ""
    if stage not in STAGES:
        print(f"usage: python -m training {{{','.join(STAGES)}}} [options]", file=sys.stderr)
        return 2
    print(f"error: the '{stage}' stage ({STAGES[stage]}) is not built yet; "
          "`make dataset` and `make paper` are", file=sys.stderr)
    return 3


if __name__ == "__main__":
    raise SystemExit(main())
