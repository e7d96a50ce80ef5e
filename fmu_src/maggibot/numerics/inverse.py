"""The converse (inverse-dynamics) problem along a manoeuvre: torques and contact forces, as CSV.

The paper's figures are in :mod:`maggibot.paper.figures`, its key numbers and the self-checks
in :mod:`maggibot.paper.key_numbers`.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..core import model
from ..core.params import Params
from .manoeuvre import Manoeuvre

#: CSV columns of ``maggibot torques`` / ``maggibot paper`` (SI units, see README).
CSV_COLUMNS = (
    "t",
    "xA",
    "yA",
    "beta",
    "vA",
    "vA_dot",
    "beta_dot",
    "beta_ddot",
    "alpha1_dot",
    "alpha2_dot",
    "alpha_dot",
    "alpha1_ddot",
    "alpha2_ddot",
    "alpha_ddot",
    "M1",
    "M2",
    "T_P",
    "T_10",
    "T_20",
    "lambda1",
    "lambda2",
    "E",
    "P_in",
    "P_roll",
    "mu_req1",
    "mu_req2",
)

UNITS = {
    "t": "s",
    "xA": "m",
    "yA": "m",
    "beta": "rad",
    "vA": "m/s",
    "vA_dot": "m/s2",
    "beta_dot": "rad/s",
    "beta_ddot": "rad/s2",
    "alpha1_dot": "rad/s",
    "alpha2_dot": "rad/s",
    "alpha_dot": "rad/s",
    "alpha1_ddot": "rad/s2",
    "alpha2_ddot": "rad/s2",
    "alpha_ddot": "rad/s2",
    "M1": "N.m",
    "M2": "N.m",
    "T_P": "N",
    "T_10": "N",
    "T_20": "N",
    "lambda1": "N",
    "lambda2": "N",
    "E": "J",
    "P_in": "W",
    "P_roll": "W",
    "mu_req1": "1",
    "mu_req2": "1",
}


def solve(p: Params, man: Manoeuvre, dt: float = 0.01, t: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Inverse dynamics along ``man``: every CSV column as an array (SI units)."""
    s = man.sample(p, t=t, dt=dt)
    n = s["t"].size
    cols = {k: np.empty(n) for k in ("M1", "M2", "T_P", "T_10", "T_20", "lambda1", "lambda2", "E")}
    cols.update({k: np.empty(n) for k in ("P_in", "P_roll", "mu_req1", "mu_req2")})
    for i in range(n):
        a1d, a2d = float(s["alpha1_dot"][i]), float(s["alpha2_dot"][i])
        a1dd, a2dd = float(s["alpha1_ddot"][i]), float(s["alpha2_ddot"][i])
        M1, M2 = model.inverse(p, a1d, a2d, a1dd, a2dd)
        f = model.contact_forces(p, float(s["beta"][i]), a1d, a2d, a1dd, a2dd, M1, M2)
        cols["M1"][i], cols["M2"][i] = M1, M2
        cols["T_P"][i], cols["T_10"][i], cols["T_20"][i] = f.T_P, f.T_10, f.T_20
        cols["lambda1"][i], cols["lambda2"][i] = f.lambda1, f.lambda2
        cols["E"][i] = model.kinetic_energy(p, a1d, a2d)
        cols["P_in"][i] = model.input_power(M1, M2, a1d, a2d)
        cols["P_roll"][i] = model.rolling_loss_power(p, a1d, a2d)
        cols["mu_req1"][i], cols["mu_req2"][i] = model.friction_use(p, f.T_P, f.T_10, f.T_20)[:2]
    s.update(cols)
    return s


def write_csv(path: Path, data: dict[str, np.ndarray], columns: tuple[str, ...] = CSV_COLUMNS) -> None:
    """Write the columns (header row, then one row per time) to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for i in range(data["t"].size):
            w.writerow([f"{float(data[c][i]):.12g}" for c in columns])
