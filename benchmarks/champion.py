"""What the benchmarks share: the champion they measure (CPU), or None with the reason
printed (a checkout without `make all` skips the benchmark instead of failing it), and the
holdout figures of the accuracy gates of issue #27."""
import numpy as np

from rom import Workbench
from rom.surrogate.model import RegistryError


def champion_or_skip():
    try:
        return Workbench.load(device="cpu")
    except RegistryError as exc:
        print(f"skipped: {exc}")
        return None


def gate_figures(met: dict) -> dict:
    """The gated holdout figures of training.train.evaluate_surrogate's metrics, rounded."""
    return {"worst RMSE near stable [dB]": round(met["oaspl_worst_db"]["rmse_near_stable"], 2),
            "margin R2": round(met["stability_margin"]["r2"], 4),
            "OASPL R2": round(met["oaspl_proxy_db"]["r2"], 4),
            "stable acc": round(met["stable"]["accuracy"], 3),
            "p_hard Brier near stable":
                round(met.get("hard", {}).get("brier_near_stable", np.nan), 4)}
