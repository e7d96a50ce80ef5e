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

    def save(fig, name: str) -> None:  # type: ignore[no-untyped-def]
        fig.tight_layout()
        paths.append(out / name)
        atomic_save(paths[-1], lambda tmp: fig.savefig(tmp, dpi=120), "figure")
        plt.close(fig)

    # (file, title, curves: (column, line style, label)) of the time plots
    plots = (
        (
            "fig3a_wheels.png",
            "Fig. 3a analogue: wheel angular velocities and acceleration",
            (
                ("alpha1_dot", "-", r"$\dot\alpha_1$ [rad/s]"),
                ("alpha2_dot", "-", r"$\dot\alpha_2$ [rad/s]"),
                ("alpha_dot", "--", r"$\dot\alpha$ [rad/s]"),
                ("alpha_ddot", ":", r"$\ddot\alpha$ [rad/s$^2$]"),
            ),
        ),
        (
            "fig3b_frame.png",
            "Fig. 3b analogue: frame angle, rate and acceleration",
            (
                ("beta", "-", r"$\beta$ [rad]"),
                ("beta_dot", "-", r"$\dot\beta$ [rad/s]"),
                ("beta_ddot", ":", r"$\ddot\beta$ [rad/s$^2$]"),
            ),
        ),
        (
            "fig4_torques.png",
            "Fig. 4 analogue: driving torques",
            (("M1", "-", "$M_1$ (right wheel) [N.m]"), ("M2", "-", "$M_2$ (left wheel) [N.m]")),
        ),
    )
    for name, title, curves in plots:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for column, style, label in curves:
            ax.plot(t, data[column], style, label=label)
        ax.set_title(title)
        shade(ax)
        ax.legend(loc="best")
        save(fig, name)

    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    ax.plot(data["xA"], data["yA"])
    ax.set_aspect("equal")
    ax.set_xlabel("xA [m]")
    ax.set_ylabel("yA [m]")
    ax.set_title("Path of point A")
    ax.grid(alpha=0.3)
    save(fig, "path.png")
    return paths
