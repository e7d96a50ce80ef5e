"""The paper's figures (Fig. 3 and Fig. 4 analogues) from the inverse dynamics along a manoeuvre."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.files import atomic_save, ensure_parent
from ..numerics.manoeuvre import Manoeuvre


def write_figures(out: Path, data: dict[str, np.ndarray], man: Manoeuvre) -> list[Path]:
    """Fig. 3a (wheel rates), Fig. 3b (frame angles) and Fig. 4 (torques) as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ensure_parent(out / "fig3a_wheels.png", "figure")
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
    atomic_save(paths[-1], lambda tmp: fig.savefig(tmp, dpi=120), "figure")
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
    atomic_save(paths[-1], lambda tmp: fig.savefig(tmp, dpi=120), "figure")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, data["M1"], label="$M_1$ (right wheel) [N.m]")
    ax.plot(t, data["M2"], label="$M_2$ (left wheel) [N.m]")
    ax.set_title("Fig. 4 analogue: driving torques")
    shade(ax)
    ax.legend(loc="best")
    fig.tight_layout()
    paths.append(out / "fig4_torques.png")
    atomic_save(paths[-1], lambda tmp: fig.savefig(tmp, dpi=120), "figure")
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
    atomic_save(paths[-1], lambda tmp: fig.savefig(tmp, dpi=120), "figure")
    plt.close(fig)
    return paths
