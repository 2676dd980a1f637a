"""Linear forced response to the supply ripple (PHYSICS.md §4 ripple, linearized): a cheap
physics feature for the noise targets. Exact for a stable design in the small-ripple limit."""

from __future__ import annotations

import numpy as np

from rom.physics.acoustics import BACKGROUND_DB, P_REF_PA, TRANSMISSION_LOSS_DB, a_weighting_db
from rom.physics.model import bulk_modulus
from rom.physics.params import ModelParams
from rom.physics.stability import LinearBatch


def ripple_response(p: ModelParams, lin: LinearBatch) -> dict[str, np.ndarray]:
    """Amplitudes of x [m] and p3 [Pa] forced by Qin = Q0 eps sin(w_r t) through the Jacobian:
    v = (j w_r I - J)^-1 B Q0 eps, B = df/dQin = E_e(p1) / V1 on the p1 row (Eq. 6)."""
    b = np.zeros((p.n, 5))
    b[:, 2] = bulk_modulus(lin.eq.p1, p)[0] / p.V1
    ok = np.isfinite(lin.jacobian).all(axis=(1, 2)) & np.isfinite(b).all(axis=1)
    amp_x = np.full(p.n, np.nan)
    amp_p3 = np.full(p.n, np.nan)
    if ok.any():
        jw = 1j * p.wr[ok]
        m = jw[:, None, None] * np.eye(5)[None] - lin.jacobian[ok]
        v = np.linalg.solve(m, (b[ok] * (p.Q0[ok] * p.eps[ok])[:, None])[..., None])[..., 0]
        amp_x[ok], amp_p3[ok] = np.abs(v[:, 0]), np.abs(v[:, 4])
    return {"x_amp_m": amp_x, "p3_amp_pa": amp_p3}


def ripple_level_db(p3_amp_pa, f_hz, transmission_loss_db: float = TRANSMISSION_LOSS_DB,
                    background_db: float = BACKGROUND_DB):
    """A-weighted level of a p3 sinusoid of amplitude p3_amp_pa at f_hz, as the OASPL proxy
    computes it (rms^2 = a^2/2, minus transmission loss, power-summed with the background)."""
    with np.errstate(divide="ignore"):
        level = (10 * np.log10(np.asarray(p3_amp_pa) ** 2 / 2 / P_REF_PA**2)
                 + a_weighting_db(f_hz) - transmission_loss_db)
    return 10 * np.log10(10 ** (level / 10) + 10 ** (background_db / 10))
