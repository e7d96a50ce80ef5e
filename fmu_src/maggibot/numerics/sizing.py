"""Motor sizing: the converse problem as a tool (per-wheel torque, speed, power, energy).

Every figure is computed from :func:`maggibot.numerics.inverse.solve` (the inverse dynamics along the
manoeuvre).  Time averages and integrals use the trapezoidal rule on the sample grid.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..core import model
from ..core.files import atomic_save, atomic_write
from ..core.params import Params
from . import inverse
from .manoeuvre import Manoeuvre, ManoeuvreError

#: Per-wheel figures, their units and what they mean (the JSON keys).
FIGURES: dict[str, tuple[str, str]] = {
    "M_peak": ("N.m", "peak driving torque |M|"),
    "M_rms": ("N.m", "RMS driving torque over the manoeuvre"),
    "speed_peak": ("rad/s", "peak wheel speed |alpha_dot|"),
    "P_peak": ("W", "peak mechanical power M alpha_dot (positive: driving)"),
    "P_min": ("W", "most negative mechanical power (braking; < 0 means the motor absorbs)"),
    "P_mean": ("W", "mean mechanical power over the manoeuvre"),
    "energy": ("J", "net mechanical energy delivered by the motor"),
    "rolling_loss": ("J", "energy dissipated by the wheel's rolling resistance"),
    "mu_req_peak": ("1", "peak floor friction coefficient the wheel needs (no slip)"),
    "mu_req_peak_t": ("s", "time of mu_req_peak"),
}
WHEELS = ("wheel1", "wheel2")


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def size(p: Params, man: Manoeuvre, dt: float = 0.01) -> dict[str, Any]:
    """Sizing figures per wheel for manoeuvre ``man``: ``{"wheel1": {...}, "wheel2": {...},
    "duration": s, "units": {...}}`` (SI), plus the sampled operating points under
    ``"_points"`` (t, alpha_dot, M per wheel; not written to JSON)."""
    if not (math.isfinite(dt) and dt > 0):
        raise ManoeuvreError(f"dt={dt}: the sampling interval must be finite and > 0 [s]")
    n = max(1, math.ceil(man.duration / dt - 1e-9))
    d = inverse.solve(p, man, t=np.linspace(0.0, man.duration, n + 1))
    t = d["t"]
    T = float(t[-1] - t[0])
    R = np.array(
        [
            model.rolling_torques(p, float(a), float(b))
            for a, b in zip(d["alpha1_dot"], d["alpha2_dot"], strict=True)
        ]
    )
    out: dict[str, Any] = {"duration": T}
    points: dict[str, dict[str, np.ndarray]] = {}
    for k, w in enumerate(WHEELS, 1):
        M = d[f"M{k}"]
        ad = d[f"alpha{k}_dot"]
        P = M * ad
        out[w] = {
            "M_peak": float(np.abs(M).max()),
            "M_rms": float(np.sqrt(_trapz(M**2, t) / T)),
            "speed_peak": float(np.abs(ad).max()),
            "P_peak": float(P.max()),
            "P_min": float(P.min()),
            "P_mean": _trapz(P, t) / T,
            "energy": _trapz(P, t),
            "rolling_loss": _trapz(R[:, k - 1] * ad, t),
        }
        mu = d[f"mu_req{k}"]
        i = int(np.argmax(mu))
        out[w]["mu_req_peak"] = float(mu[i])
        out[w]["mu_req_peak_t"] = float(t[i])
        points[w] = {"t": t, "alpha_dot": ad, "M": M}
    # the floor friction the manoeuvre needs: the larger wheel's peak, and the floor's margin
    out["mu_needed"] = max(out[w]["mu_req_peak"] for w in WHEELS)
    out["mu"] = p.mu
    out["units"] = {name: unit for name, (unit, _) in FIGURES.items()} | {
        "duration": "s",
        "mu_needed": "1",
        "mu": "1",
    }
    out["_points"] = points
    return out


def format_table(res: dict[str, Any]) -> str:
    """The sizing figures as a text table."""
    lines = [f"{'figure':<14} {'unit':<6} {'wheel1 (right)':>15} {'wheel2 (left)':>15}  meaning", "-" * 100]
    for name, (unit, text) in FIGURES.items():
        lines.append(
            f"{name:<14} {unit:<6} {res['wheel1'][name]:>15.6g} {res['wheel2'][name]:>15.6g}  {text}"
        )
    lines.append(f"manoeuvre duration {res['duration']:.4f} s")
    verdict = "no slip" if res["mu_needed"] <= res["mu"] else "a wheel SLIPS (no-slip model invalid there)"
    need, mu = res["mu_needed"], res["mu"]
    lines.append(f"floor friction the manoeuvre needs: mu >= {need:.6g} (floor mu = {mu:.6g}: {verdict})")
    return "\n".join(lines)


def write_json(path: Path, res: dict[str, Any], extra: dict[str, Any] | None = None) -> None:
    """Write the figures (no sampled points) as JSON."""
    data = {k: v for k, v in res.items() if not k.startswith("_")}
    data.update(extra or {})
    atomic_write(path, json.dumps(data, indent=2) + "\n", "--json")


def write_plot(path: Path, res: dict[str, Any]) -> None:
    """Torque-speed plane: the operating points of both wheels, peak and RMS torque."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for w, colour in zip(WHEELS, ("C0", "C1"), strict=True):
        pts = res["_points"][w]
        ax.plot(pts["alpha_dot"], pts["M"], ".", ms=2, color=colour, label=f"{w} operating points")
        ax.axhline(res[w]["M_rms"], color=colour, ls="--", lw=0.8, label=f"{w} RMS torque")
        i = int(np.argmax(np.abs(pts["M"])))
        ax.plot(
            pts["alpha_dot"][i], pts["M"][i], "o", color=colour, mfc="none", ms=9, label=f"{w} peak torque"
        )
    ax.set_xlabel("wheel speed alpha_dot [rad/s]")
    ax.set_ylabel("driving torque M [N.m]")
    ax.set_title("Torque-speed operating points (at the wheel)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    try:  # format given: the file is exactly ``path`` (matplotlib would add .png to a bare name)
        atomic_save(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"), "--plot")
    finally:
        plt.close(fig)
