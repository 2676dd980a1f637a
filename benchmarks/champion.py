"""The champion a benchmark measures (CPU), or None with the reason printed: a checkout
without `make all` skips the benchmark instead of failing it."""
from rom import Workbench
from rom.surrogate.model import RegistryError


def champion_or_skip():
    try:
        return Workbench.load(device="cpu")
    except RegistryError as exc:
        print(f"skipped: {exc}")
        return None
