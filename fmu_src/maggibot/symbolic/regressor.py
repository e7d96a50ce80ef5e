"""The identification regressor, derived from Maggi's equations and generated into Python.

Maggi's equations of :func:`maggibot.symbolic.derivation.maggi_form` read ``M e'' + h = Theta``
with ``Theta_i = M_i - R_i``.  With the geometry ``r, l1`` known they are linear in six base
parameters

    theta = (M11, M12, M22, m4_l2, R1, R2)

(the entries of the constant mass matrix, the coupling coefficient ``m4 l2`` of the velocity
terms, and the rolling-resistance torques ``R_i = N_i f_i``): ``M_i = Y_i(e', e'') . theta``.
The rolling torque is ``R_i rho_i`` with ``rho_i = 1`` (paper model) or
``tanh(alpha_i_dot / rolling_eps)`` (smooth model), as in :func:`maggibot.core.model.rolling_torques`.

The regressor splits into ``Y = Y_acc(e'') + Y_vel(e', rho)``; ``Y_acc`` is linear in ``e''``
with constant coefficients (checked here), so over a time window its integral is
``Y_acc(delta e')``: the identification never differentiates measured rates.

The mass-matrix entries are affine in the frame's mass ``m4`` and its yaw inertia about the
axle midpoint ``J4A = Iz4 + m4 l2^2`` (the wheels' data known): ``[M11, M12, M22] = c + B [m4, J4A]``.

``python -m maggibot.symbolic.regressor`` rewrites :mod:`maggibot.numerics.identify_regressor`
(checked in; a test asserts regenerating gives the same text), so ``maggibot identify`` needs no
sympy at run time.
"""

from __future__ import annotations

import argparse
from functools import cache
from pathlib import Path

import sympy as sp

from . import derivation as d

#: The base parameters, in regressor column order.
BASE_NAMES = ("M11", "M12", "M22", "m4_l2", "R1", "R2")
#: Where the generated module lives (source tree).
GENERATED_PATH = Path(__file__).resolve().parent.parent / "numerics" / "identify_regressor.py"

M11, M12, M22, m4_l2 = sp.symbols("M11 M12 M22 m4_l2", real=True)
rho1, rho2 = sp.symbols("rho1 rho2", real=True)
J4A = sp.Symbol("J4A", real=True)
THETA = sp.Matrix([M11, M12, M22, m4_l2, d.R1, d.R2])


@cache
def regressor() -> tuple[sp.Matrix, sp.Matrix]:
    """(Y_acc, Y_vel): 2x6 matrices with ``M = (Y_acc + Y_vel) theta`` (torques M1, M2)."""
    f = d.maggi_form()
    if sp.simplify(f.M[0, 1] - f.M[1, 0]) != 0:
        raise AssertionError("mass matrix of the derivation is not symmetric")
    edd = sp.Matrix([d.alpha1_dd, d.alpha2_dd])
    torque = f.M * edd + f.h + sp.Matrix([d.R1 * rho1, d.R2 * rho2])  # Theta = M - R rho
    if sp.simplify(f.Theta - sp.Matrix([d.M1 - d.R1, d.M2 - d.R2])) != sp.zeros(2, 1):
        raise AssertionError("Theta of the derivation is not M - R")
    # base parameters in: mass-matrix entries as symbols, m4 l2 as one symbol
    sub_M = {f.M[0, 0]: M11, f.M[0, 1]: M12, f.M[1, 1]: M22}
    lin = (f.M.subs(sub_M) * edd).applyfunc(sp.expand)
    h = f.h.applyfunc(lambda e: sp.expand(e.subs(d.m4, m4_l2 / d.l2)))
    full = lin + h + sp.Matrix([d.R1 * rho1, d.R2 * rho2])
    Y = full.jacobian(THETA).applyfunc(sp.simplify)
    if (Y * THETA - full).applyfunc(sp.expand) != sp.zeros(2, 1):
        raise AssertionError("the Maggi equations are not linear in the base parameters")
    rest = set().union(*(e.free_symbols for e in Y)) - {d.r, d.l1, d.alpha1_d, d.alpha2_d, rho1, rho2}
    if rest - {d.alpha1_dd, d.alpha2_dd}:
        raise AssertionError(f"regressor depends on unknown parameters {rest}")
    Y_acc = Y.applyfunc(lambda e: sp.expand(e).subs({d.alpha1_d: 0, d.alpha2_d: 0, rho1: 0, rho2: 0}))
    Y_vel = (Y - Y_acc).applyfunc(sp.simplify)
    for e in Y_acc:
        for s in (d.alpha1_dd, d.alpha2_dd):
            if sp.diff(e, s, 2) != 0 or sp.diff(e, s).free_symbols - {d.r, d.l1}:
                raise AssertionError("acceleration part is not linear with constant coefficients")
    if any(e.has(d.alpha1_dd) or e.has(d.alpha2_dd) for e in Y_vel):
        raise AssertionError("velocity part depends on accelerations")
    # the check that the regressor reproduces the derivation's torques
    back = (Y_acc + Y_vel) * THETA
    phys = {M11: f.M[0, 0], M12: f.M[0, 1], M22: f.M[1, 1], m4_l2: d.m4 * d.l2}
    if (back.subs(phys) - torque).applyfunc(sp.simplify) != sp.zeros(2, 1):
        raise AssertionError("regressor does not reproduce the Maggi equations")
    return Y_acc, Y_vel


@cache
def mass_entries_affine() -> tuple[sp.Matrix, sp.Matrix]:
    """(c, B) with ``[M11, M12, M22] = c + B [m4, J4A]``, ``J4A = Iz4 + m4 l2^2``."""
    f = d.maggi_form()
    entries = sp.Matrix([f.M[0, 0], f.M[0, 1], f.M[1, 1]])
    e = entries.applyfunc(lambda x: sp.expand(x.subs(d.Iz4, J4A - d.m4 * d.l2**2)))
    if any(x.has(d.l2) or x.has(d.Iz4) for x in e):
        raise AssertionError("mass matrix is not a function of m4 and J4A")
    B = e.jacobian(sp.Matrix([d.m4, J4A])).applyfunc(sp.simplify)
    c = (e - B * sp.Matrix([d.m4, J4A])).applyfunc(sp.simplify)
    if any(x.has(d.m4) or x.has(J4A) for x in (*B, *c)):
        raise AssertionError("mass matrix is not affine in m4 and J4A")
    return c, B


def _py(e: sp.Expr) -> str:
    e = sp.simplify(e)
    return "zero" if e == 0 else sp.pycode(e, fully_qualified_modules=False)


def _line(text: str) -> str:
    return text + ("  # noqa: E501" if len(text) > 110 else "")


def _rows(M: sp.Matrix, indent: str) -> str:
    lines = []
    for i in range(M.rows):
        lines.append(indent + "(")
        lines += [_line(f"{indent}    {_py(M[i, j])},") for j in range(M.cols)]
        lines.append(indent + "),")
    return "\n".join(lines)


def generated_source() -> str:
    """The text of :mod:`maggibot.numerics.identify_regressor`."""
    Y_acc, Y_vel = regressor()
    c, B = mass_entries_affine()
    f = d.maggi_form()
    names = ", ".join(f'"{n}"' for n in BASE_NAMES)
    return f'''# fmt: off
"""Generated by ``python -m maggibot.symbolic.regressor``; do not edit by hand.

The identification regressor of Maggi's equations (see :mod:`maggibot.symbolic.regressor`):
``M_i = sum_j (Y_acc + Y_vel)[i][j] theta_j`` with theta = {BASE_NAMES}.
Plain arithmetic: works on floats and numpy arrays alike.
"""

from __future__ import annotations

from typing import Any

BASE_NAMES = ({names})


def regressor_acceleration(
    alpha1_ddot: Any, alpha2_ddot: Any, r: float, l1: float
) -> tuple[tuple[Any, ...], ...]:
    """Y_acc (2x6), linear in the wheel accelerations [rad/s2] (pass rate changes to integrate)."""
    zero = 0.0 * alpha1_ddot
    return (
{_rows(Y_acc, "        ")}
    )


def regressor_velocity(
    alpha1_dot: Any, alpha2_dot: Any, rho1: Any, rho2: Any, r: float, l1: float
) -> tuple[tuple[Any, ...], ...]:
    """Y_vel (2x6) from wheel rates [rad/s] and rolling shapes rho_i (1 or tanh(alpha_i_dot/eps))."""
    zero = 0.0 * alpha1_dot
    return (
{_rows(Y_vel, "        ")}
    )


def mass_matrix_entries(
    m1: float, m2: float, m4: float, r: float, l1: float, l2: float,
    Iz1: float, Iz2: float, Ix1: float, Ix2: float, Iz4: float,
) -> tuple[float, float, float]:
    """(M11, M12, M22) [kg.m2] of the physical parameters."""
    return (
{_line("        " + _py(f.M[0, 0]) + ",")}
{_line("        " + _py(f.M[0, 1]) + ",")}
{_line("        " + _py(f.M[1, 1]) + ",")}
    )


def mass_matrix_affine(
    m1: float, m2: float, r: float, l1: float, Iz1: float, Iz2: float, Ix1: float, Ix2: float
) -> tuple[tuple[Any, ...], tuple[tuple[Any, ...], ...]]:
    """(c, B) with [M11, M12, M22] = c + B [m4, J4A], J4A = Iz4 + m4 l2**2 [kg.m2]."""
    zero = 0.0  # noqa: F841 (an entry that is 0 prints as zero)
    return (
        (
{chr(10).join(_line("            " + _py(x) + ",") for x in c)}
        ),
        (
{_rows(B, "            ")}
        ),
    )
'''


def write(path: Path = GENERATED_PATH) -> bool:
    """Rewrite the generated module; True if it changed."""
    text = generated_source()
    old = path.read_text() if path.is_file() else None
    if old != text:
        path.write_text(text)
    return old != text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="regenerate maggibot/numerics/identify_regressor.py")
    ap.parse_args(argv)
    print(f"{GENERATED_PATH}: {'rewritten' if write() else 'unchanged'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
