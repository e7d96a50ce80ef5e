"""The converse (inverse-dynamics) problem along a manoeuvre: torques and contact forces.

Also the paper's figures (Fig. 3 and Fig. 4 analogues), its CSV and the key numbers.
"""

from __future__ import annotations

import csv
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import model
from .manoeuvre import Manoeuvre
from .params import Params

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
}


def solve(p: Params, man: Manoeuvre, dt: float = 0.01, t: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Inverse dynamics along ``man``: every CSV column as an array (SI units)."""
    s = man.sample(p, t=t, dt=dt)
    n = s["t"].size
    cols = {k: np.empty(n) for k in ("M1", "M2", "T_P", "T_10", "T_20", "lambda1", "lambda2", "E")}
    cols.update({"P_in": np.empty(n), "P_roll": np.empty(n)})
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
    s.update(cols)
    return s


@dataclass(frozen=True)
class KeyNumbers:
    """The numbers a reader checks against the paper's Fig. 4 [N.m]."""

    straight_M: float
    arc_M1: float
    arc_M2: float
    startup_max_M: float
    braking_min_M: float

    def rows(self) -> list[tuple[str, float, str]]:
        return [
            ("steady straight torque M1 = M2", self.straight_M, "N.m"),
            ("steady arc M1 (outer, right wheel)", self.arc_M1, "N.m"),
            ("steady arc M2 (inner, left wheel)", self.arc_M2, "N.m"),
            ("start-up peak torque", self.startup_max_M, "N.m"),
            ("braking minimum torque", self.braking_min_M, "N.m"),
        ]


def key_numbers(p: Params, man: Manoeuvre) -> KeyNumbers:
    """Torques at the middle of the straight and of the arc, and the extremes of start-up and braking."""
    torques = man.torque_function(p)
    phases = {name: (a, b) for name, a, b in man.phases}
    a, b = phases["straight"]
    st = torques(0.5 * (a + b))
    if "arc" in phases:
        a, b = phases["arc"]
        arc = torques(0.5 * (a + b))
    else:
        arc = st
    a, b = phases["start-up"]
    ts = np.linspace(a, b, 401)
    up = max(max(torques(float(t))) for t in ts)
    a, b = phases["braking"]
    ts = np.linspace(a, b, 401)
    down = min(min(torques(float(t))) for t in ts)
    return KeyNumbers(st[0], arc[0], arc[1], up, down)


def write_csv(path: Path, data: dict[str, np.ndarray], columns: tuple[str, ...] = CSV_COLUMNS) -> None:
    """Write the columns (header row, then one row per time) to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for i in range(data["t"].size):
            w.writerow([f"{float(data[c][i]):.12g}" for c in columns])


def write_figures(out: Path, data: dict[str, np.ndarray], man: Manoeuvre) -> list[Path]:
    """Fig. 3a (wheel rates), Fig. 3b (frame angles) and Fig. 4 (torques) as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    t = data["t"]
    paths = []

    def shade(ax) -> None:  # type: ignore[no-untyped-def]
        for k, (_, a, _b) in enumerate(man.phases):
            if k:
                ax.axvline(a, color="0.8", lw=0.8, zorder=0)
        ax.grid(alpha=0.3)
        ax.set_xlabel("t [s]")

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, data["alpha1_dot"], label=r"$\dot\alpha_1$ [rad/s]")
    ax.plot(t, data["alpha2_dot"], label=r"$\dot\alpha_2$ [rad/s]")
    ax.plot(t, data["alpha_dot"], "--", label=r"$\dot\alpha$ [rad/s]")
    ax.plot(t, data["alpha_ddot"], ":", label=r"$\ddot\alpha$ [rad/s$^2$]")
    ax.set_title("Fig. 3a analogue: wheel angular velocities and acceleration")
    shade(ax)
    ax.legend(loc="best")
    fig.tight_layout()
    paths.append(out / "fig3a_wheels.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, data["beta"], label=r"$\beta$ [rad]")
    ax.plot(t, data["beta_dot"], label=r"$\dot\beta$ [rad/s]")
    ax.plot(t, data["beta_ddot"], ":", label=r"$\ddot\beta$ [rad/s$^2$]")
    ax.set_title("Fig. 3b analogue: frame angle, rate and acceleration")
    shade(ax)
    ax.legend(loc="best")
    fig.tight_layout()
    paths.append(out / "fig3b_frame.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, data["M1"], label="$M_1$ (right wheel) [N.m]")
    ax.plot(t, data["M2"], label="$M_2$ (left wheel) [N.m]")
    ax.set_title("Fig. 4 analogue: driving torques")
    shade(ax)
    ax.legend(loc="best")
    fig.tight_layout()
    paths.append(out / "fig4_torques.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    ax.plot(data["xA"], data["yA"])
    ax.set_aspect("equal")
    ax.set_xlabel("xA [m]")
    ax.set_ylabel("yA [m]")
    ax.set_title("Path of point A")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / "path.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


@dataclass(frozen=True)
class Checks:
    """Self-checks of the converse problem on a manoeuvre."""

    round_trip_error: float  # max |A_reference - A_commanded| driving with the torques [m]
    energy_residual: float  # max |work - rolling loss - dE| over the phase ends [J]


def checks(p: Params, man: Manoeuvre, dt: float = 0.01) -> Checks:
    """Drive the reference solver with the inverse-dynamics torques and compare with the
    commanded path; integrate motor power minus rolling loss and compare with the kinetic energy."""
    from scipy.integrate import quad

    from . import reference

    s = man.sample(p, dt=dt)
    f = man.torque_function(p)
    tr = reference.simulate(p, f, man.duration, t_eval=s["t"], breakpoints=man.breakpoints)
    err = float(np.max(np.hypot(tr["xA"] - s["xA"], tr["yA"] - s["yA"])))

    def rates(t: float) -> tuple[float, float]:
        v, _, w, _ = man.profile(t)
        return model.wheel_rates(p, v, w)

    def net_power(t: float) -> float:
        a1, a2 = rates(t)
        M1, M2 = f(t)
        return model.input_power(M1, M2, a1, a2) - model.rolling_loss_power(p, a1, a2)

    E0 = model.kinetic_energy(p, *rates(0.0))
    work, worst = 0.0, 0.0
    edges = [0.0, *man.breakpoints, man.duration]
    for a, b in itertools.pairwise(edges):
        work += quad(net_power, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
        worst = max(worst, abs(work - (model.kinetic_energy(p, *rates(b)) - E0)))
    return Checks(err, worst)
