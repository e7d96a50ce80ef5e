"""Generate the Python float model's fast paths from the sympy derivation.

``python -m maggibot.symbolic.codegen_python`` rewrites ``maggibot/core/_generated.py``
(checked in; a test asserts that regenerating gives an identical file).  It starts from the
C core's prepared model (:mod:`maggibot.symbolic.codegen_c`: the equations of
:mod:`maggibot.symbolic.derivation`, the rolling law of
:func:`~maggibot.symbolic.derivation.rolling_torques`, the stiffness bound of
:func:`~maggibot.symbolic.derivation.smooth_stiffness`) and prints it as standard-library
Python: parameter-only constants ``k0 ..`` hoisted out of polynomials in the quasi-velocities
vA, beta_dot (fewer products than in the wheel rates, which matters in Python), one set of
functions per rolling model so the hot loop has no branch.

In each model's functions (``paper(k)``, ``smooth(k)``: closures over the constants), ``rk4``
is RK4 on ``rhs`` with the stages unrolled: each stage is the text of the right-hand side's
body with the stage's local names, so it performs the same floating-point operations in the
same order as :func:`maggibot.core.integrator.rk4` on ``rhs`` (the same bits; tested).  Only
the wheel rates and beta enter the right-hand side, so the stage values of xA, yA, alpha1,
alpha2 are never formed.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from ..core.model import DERIVED_NAMES
from ..core.params import ROLLING_MODELS
from . import derivation as d
from .codegen_c import (
    _PSYM,
    _REAL_FIELDS,
    M1,
    M2,
    R1,
    R2,
    THETA,
    _Consts,
    _model,
    _plain,
    a1d,
    a1dd,
    a2d,
    a2dd,
    cb,
    sb,
    smooth_stiffness,
)

#: The generated module (source tree; it ships inside the Python FMUs with the rest of core/).
TARGET = Path(__file__).resolve().parent.parent / "core" / "_generated.py"


class _Printer(PythonCodePrinter):
    """Plain expressions: bare math names (bound as locals), small powers as products."""

    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": False, "standard": "python3"})

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, exp = expr.args
        if exp == 2 and base.is_Atom:
            return f"{self.parenthesize(base, 100)}*{self.parenthesize(base, 100)}"
        if exp == -1:
            return f"1.0/{self.parenthesize(base, 100)}"
        return super()._print_Pow(expr, rational)


_PRINTER = _Printer()
_K = re.compile(r"k\[(\d+)\]")


def _py(e: sp.Expr) -> str:
    return _K.sub(r"k\1", _PRINTER.doprint(e))


def _no_squares(
    repl: list[tuple[sp.Symbol, sp.Expr]], reduced: list[sp.Expr], prefix: str
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """CSE output with the bases of squares of sums as temporaries too, so every square prints
    as a product (``q*q`` overflows to inf like the rest of the arithmetic; ``(..)**2`` raises)."""
    names = sp.numbered_symbols(prefix)
    out: list[tuple[sp.Symbol, sp.Expr]] = []

    def split(e: sp.Expr) -> sp.Expr:
        for sq in sorted(e.atoms(sp.Pow), key=sp.count_ops):
            if sq.exp == 2 and not sq.base.is_Atom and sq in e.atoms(sp.Pow):
                q = next(names)
                out.append((q, split(sq.base)))
                e = e.xreplace({sq: q**2})
        return e

    for sym, value in repl:
        out.append((sym, split(value)))
    return out, [split(e) for e in reduced]


def _cse(targets: Sequence[tuple[str, sp.Expr]], prefix: str, indent: str) -> list[str]:
    """``target = expr`` lines with common subexpressions shared (temporaries ``<prefix>0 ..``)."""
    repl, reduced = sp.cse(
        [e for _, e in targets], symbols=sp.numbered_symbols(prefix), optimizations="basic"
    )
    repl, reduced = _no_squares(repl, reduced, "q" + prefix)
    lines = [f"{indent}{s} = {_py(v)}" for s, v in repl]
    return lines + [f"{indent}{t} = {_py(e)}" for (t, _), e in zip(targets, reduced, strict=True)]


class hypot(sp.Function):
    """sqrt(a^2 + b^2 + ...) without overflow of the squares."""


#: The quasi-velocities (maggibot.core.model): vA [m/s] and beta_dot [rad/s].
vA, beta_dot = sp.symbols("vA beta_dot", real=True)


@dataclass(frozen=True)
class _PyModel:
    """The C core's prepared model (:func:`maggibot.symbolic.codegen_c._model`) re-hoisted for
    Python, where every operation costs: the velocity terms, contact forces and energy are
    polynomials in the quasi-velocities vA, beta_dot (which the kinematics computes anyway)
    rather than in the wheel rates, fewer products per stage."""

    quasi: tuple[sp.Expr, ...]  # vA, beta_dot of the wheel rates
    kin: tuple[sp.Expr, sp.Expr]  # xA_dot, yA_dot in cb, sb, vA
    acc: tuple[sp.Expr, sp.Expr]  # alpha1_ddot, alpha2_ddot in Theta1, Theta2, vA, beta_dot
    rolling: dict[str, tuple[sp.Expr, sp.Expr]]  # R1, R2 in the wheel rates
    derived: list[sp.Expr]  # DERIVED_NAMES in cb, sb, vA, beta_dot, alpha_ddot, Theta
    consts: list[sp.Expr]  # k0 .. of setup()


@cache
def _pymodel() -> _PyModel:
    m = _model()
    back = {sp.Symbol(f"k[{i}]", real=True): e for i, e in enumerate(m.consts)}
    P = _PSYM
    rates = {a1d: (vA + P["l1"] * beta_dot) / P["r"], a2d: (vA - P["l1"] * beta_dot) / P["r"]}
    k = _Consts()

    def hoist(e: sp.Expr, gens: Sequence[sp.Symbol], in_quasi: bool = True) -> sp.Expr:
        full = e.xreplace(back)
        return k.poly(full.xreplace(rates) if in_quasi else full, gens)

    quasi = tuple(sp.factor_terms(hoist(e, [a1d, a2d], False)) for e in (m.derived[1], m.kin[2]))
    kin = (hoist(m.kin[0], [cb, sb, vA]), hoist(m.kin[1], [cb, sb, vA]))
    acc = (hoist(m.acc[0], [*THETA, vA, beta_dot]), hoist(m.acc[1], [*THETA, vA, beta_dot]))
    rolling = {
        name: (k.hoisted(r1.xreplace(back), [a1d, a2d]), k.hoisted(r2.xreplace(back), [a1d, a2d]))
        for name, (r1, r2) in m.rolling.items()
    }
    # the torques enter the derived outputs only as Theta_i = M_i - R_i, which the body has
    gens = [cb, sb, vA, beta_dot, a1dd, a2dd, *THETA]
    theta = {M1: THETA[0] + R1, M2: THETA[1] + R2, sp.Symbol("dx[2]"): beta_dot}
    # outputs of earlier outputs (y[j] in the C core: the friction use of the contact forces)
    earlier = {sp.Symbol(f"y[{j}]", real=True): sp.Symbol(n, real=True) for j, n in enumerate(DERIVED_NAMES)}
    derived: list[sp.Expr] = []
    for e in m.derived:
        if not e.free_symbols & set(earlier):
            derived.append(hoist(sp.expand(e.xreplace(theta)), gens))
            continue
        e = e.xreplace(back).xreplace(earlier)
        named = sorted(e.free_symbols & set(earlier.values()), key=sp.default_sort_key)
        if isinstance(e, sp.Pow) and e.exp == sp.S.Half:  # sqrt of a polynomial in outputs
            base = sp.Poly(sp.expand(e.base), *named)
            if all(sum(mono) == 2 and max(mono) == 2 for mono in base.monoms()):
                # a sum of c X^2: hypot of sqrt(c) X, finite wherever the result is
                e = hypot(*(k.const(sp.sqrt(c)) * named[mono.index(2)] for mono, c in base.terms()))
            else:
                e = sp.sqrt(k.poly(e.base, named))
        else:  # linear in outputs, coefficients of the parameters (e.g. Piecewise in mu)
            terms = [t.as_independent(*named) for t in sp.Add.make_args(sp.expand(e))]
            e = sp.Add(*(c * rest if c.is_Number else k.raw(c) * rest for c, rest in terms))
        # written out in the outputs they use, so one CSE shares them
        index = {sp.Symbol(n, real=True): derived[j] for j, n in enumerate(DERIVED_NAMES[: len(derived)])}
        derived.append(e.xreplace(index))
    return _PyModel(quasi, kin, acc, rolling, derived, k.exprs)


def _rate_body(model: str, indent: str, with_kinematics: bool = True) -> list[str]:
    """The right-hand side's body from alpha1_dot, alpha2_dot, cb = cos(beta), sb = sin(beta)
    and M1, M2: vA, beta_dot, Theta1, Theta2 (the rolling torques written in), then xA_dot,
    yA_dot (dx0, dx1, unless not ``with_kinematics``) and the accelerations (dx5, dx6)."""
    m = _pymodel()
    rolling = dict(zip((R1, R2), m.rolling[model], strict=True))
    lines = [f"{indent}vA = {_py(m.quasi[0])}", f"{indent}beta_dot = {_py(m.quasi[1])}"]
    lines += [f"{indent}{THETA[i].name} = {_py(_model().theta[i].xreplace(rolling))}" for i in range(2)]
    targets = [("dx0", m.kin[0]), ("dx1", m.kin[1])] if with_kinematics else []
    return lines + _cse([*targets, ("dx5", m.acc[0]), ("dx6", m.acc[1])], "t", indent)


def _rename(lines: Sequence[str], sub: dict[str, str]) -> list[str]:
    pat = re.compile(r"\b(" + "|".join(map(re.escape, sub)) + r")\b")
    return [pat.sub(lambda mo: sub[mo.group(1)], line) for line in lines]


def _setup(nk: int) -> list[str]:
    m = _model()
    args = ", ".join(f"{n}: float" for n in _REAL_FIELDS)
    entries = zip(("M11", "M12", "M21", "M22"), (m.M[0, 0], m.M[0, 1], m.M[1, 0], m.M[1, 1]), strict=True)
    body = _cse(list(entries), "t", "    ")
    body += [
        "    det = M11 * M22 - M12 * M21",
        "    i11, i12, i21, i22 = M22 / det, -M12 / det, -M21 / det, M11 / det",
    ]
    body += _cse([(f"k{i}", e) for i, e in enumerate(_pymodel().consts)], "u", "    ")
    body += _cse([("stiffness", smooth_stiffness())], "v", "    ")
    body.append(f"    return ({', '.join(f'k{i}' for i in range(nk))}), stiffness")
    return [
        f"def setup({args}) -> tuple[tuple[float, ...], float]:",
        '    """The constants k of the model functions (parameter-only coefficients), and the smooth',
        "    rolling model's stiffness bound [1/s] (derivation.smooth_stiffness), from the",
        '    parameters (the real fields of maggibot.core.params.Params, in order)."""',
        *body,
    ]


def _rolling_law(model: str) -> list[str]:
    """The rolling torques of the parameters, as derived (constants not hoisted)."""
    law = [_plain(e) for e in d.rolling_torques(model)]
    names = ("N1", "N2", "f1", "f2", "rolling_eps", "alpha1_dot", "alpha2_dot")
    return [
        "",
        "",
        f"def rolling_torques_{model}({', '.join(f'{n}: float' for n in names)}) -> tuple[float, float]:",
        f'    """Rolling-resistance torques (R1, R2) [N.m], {model} model (derivation.rolling_torques)."""',
        f"    return {_py(law[0])}, {_py(law[1])}",
    ]


#: RK4 stage inputs: wheel rates and heading of stage s, from the previous stage's rates.
_STAGES = {
    1: ("w1", "w2", "beta"),
    2: ("w1 + h2 * d1", "w2 + h2 * e1", "beta + h2 * b1"),
    3: ("w1 + h2 * d2", "w2 + h2 * e2", "beta + h2 * b2"),
    4: ("w1 + h * d3", "w2 + h * e3", "beta + h * b3"),
}


def _rk4(model: str, ind: str) -> list[str]:
    """RK4 on the right-hand side: stage s reads (p<s>, q<s>, cb, sb), writes (vx<s>, vy<s>,
    b<s>, d<s>, e<s>) with the right-hand side's own text, so the operations are the same."""
    r1, r2 = _pymodel().rolling[model]
    theta = _rate_body(model, ind + "    ")[2:4]
    # the paper model's Theta does not depend on the state: once, before the loop
    hoist = not ({a1d, a2d} & (r1.free_symbols | r2.free_symbols))
    rk = [
        f"{ind}def rk4(x: Sequence[float], M1: float, M2: float, step_size: float, n: int) -> list[float]:",
        f'{ind}    """Advance x by step_size [s] in n classical RK4 sub-steps, M1, M2 [N.m] held."""',
        f"{ind}    h = step_size / n",
        f"{ind}    h2 = 0.5 * h",
        f"{ind}    h6 = h / 6.0",
        f"{ind}    xA, yA, beta, a1, a2, w1, w2 = x",
        *(theta if hoist else []),
        f"{ind}    for _ in range(n):",
    ]
    for s, (p, q, z) in _STAGES.items():
        if s == 1:
            rk += [f"{ind}        p1, q1 = w1, w2", f"{ind}        cb, sb = cos(beta), sin(beta)"]
        else:
            rk += [f"{ind}        p{s}, q{s}, z = {p}, {q}, {z}", f"{ind}        cb, sb = cos(z), sin(z)"]
        sub = {"alpha1_dot": f"p{s}", "alpha2_dot": f"q{s}", "beta_dot": f"b{s}"}
        sub.update({"dx0": f"vx{s}", "dx1": f"vy{s}", "dx5": f"d{s}", "dx6": f"e{s}"})
        stage = _rate_body(model, ind + "        ")
        rk += _rename([*stage[:2], *stage[4:]] if hoist else stage, sub)
    for var, rate in (
        ("xA", "vx"),
        ("yA", "vy"),
        ("beta", "b"),
        ("a1", "p"),
        ("a2", "q"),
        ("w1", "d"),
        ("w2", "e"),
    ):
        rk.append(f"{ind}        {var} = {var} + h6 * ({rate}1 + 2.0 * ({rate}2 + {rate}3) + {rate}4)")
    rk.append(f"{ind}    return [xA, yA, beta, a1, a2, w1, w2]")
    return rk


def _collected(e: sp.Expr) -> sp.Expr:
    """e as sum of cb, sb and 1 times their coefficients (fewer operations than expanded)."""
    if any(not p.exp.is_Integer for p in e.atoms(sp.Pow)):  # e.g. a sqrt: leave it as it is
        return e
    parts = sp.collect(sp.expand(e), [cb, sb], evaluate=False)
    return sp.Add(*(key * coeff for key, coeff in parts.items()), evaluate=False)


def _factory(model: str, nk: int) -> list[str]:
    """``<model>(k)``: the model's functions with the constants k bound (closures: no unpacking
    per call, no attribute lookups in the hot loop)."""
    m = _pymodel()
    ind = "    "
    inner: list[str] = []
    inner += [
        f"{ind}def accelerations(alpha1_dot: float, alpha2_dot: float, M1: float, M2: float)"
        " -> tuple[float, float]:",
        f'{ind}    """Wheel angular accelerations [rad/s2] at wheel rates [rad/s], torques M1, M2 [N.m]."""',
        *_rate_body(model, ind + "    ", with_kinematics=False),
        f"{ind}    return dx5, dx6",
        "",
    ]
    inner += [
        f"{ind}def rhs(x: Sequence[float], M1: float, M2: float) -> list[float]:",
        f'{ind}    """Time derivative of x = [xA, yA, beta, alpha1, alpha2, alpha1_dot, alpha2_dot]."""',
        f"{ind}    alpha1_dot, alpha2_dot = x[5], x[6]",
        f"{ind}    cb, sb = cos(x[2]), sin(x[2])",
        *_rate_body(model, ind + "    "),
        f"{ind}    return [dx0, dx1, beta_dot, alpha1_dot, alpha2_dot, dx5, dx6]",
        "",
    ]
    inner += [*_rk4(model, ind), ""]
    # one CSE over the accelerations and the derived outputs, with the world-frame forces
    # collected in cos/sin(beta) (the rotation of the frame's forces)
    derived = [_collected(e).xreplace({a1dd: m.acc[0], a2dd: m.acc[1]}) for e in m.derived]
    repl, reduced = sp.cse(derived, symbols=sp.numbered_symbols("t"), optimizations="basic")
    repl, reduced = _no_squares(repl, reduced, "q")
    head = _rate_body(model, ind + "    ", with_kinematics=False)[:4]  # vA, beta_dot, Theta
    inner += [
        f"{ind}def output_values(x: Sequence[float], M1: float, M2: float) -> tuple[float, ...]:",
        f'{ind}    """({", ".join(DERIVED_NAMES)})',
        f'{ind}    at state x and torques M1, M2 [N.m]."""',
        f"{ind}    alpha1_dot, alpha2_dot = x[5], x[6]",
        f"{ind}    cb, sb = cos(x[2]), sin(x[2])",
        *head,
        *(f"{ind}    {t} = {_py(v)}" for t, v in repl),
        f"{ind}    return (",
        *(f"{ind}        {_py(e)},  # {n}" for n, e in zip(DERIVED_NAMES, reduced, strict=True)),
        f"{ind}    )",
        "",
    ]
    # the squares of mu_req1, mu_req2 alone: the FMU's cheap slip test (mu_req^2 > mu^2)
    acc_of = {a1dd: m.acc[0], a2dd: m.acc[1]}
    req = [m.derived[DERIVED_NAMES.index(n)] for n in ("mu_req1", "mu_req2")]
    sq = [sum((a**2 for a in e.args), sp.S.Zero) if isinstance(e, hypot) else e.args[0] for e in req]
    repl, reduced = sp.cse(
        [e.xreplace(acc_of) for e in sq], symbols=sp.numbered_symbols("t"), optimizations="basic"
    )
    repl, reduced = _no_squares(repl, reduced, "q")
    inner += [
        f"{ind}def mu_req_sq(x: Sequence[float], M1: float, M2: float) -> tuple[float, float]:",
        f'{ind}    """(mu_req1^2, mu_req2^2) at state x and torques M1, M2 [N.m]."""',
        f"{ind}    alpha1_dot, alpha2_dot = x[5], x[6]",
        *head,
        *(f"{ind}    {t} = {_py(v)}" for t, v in repl),
        f"{ind}    return {_py(reduced[0])}, {_py(reduced[1])}",
        "",
    ]
    used = {int(i) for line in inner for i in re.findall(r"\bk(\d+)\b", line)}
    names = [f"k{i}" if i in used else "_" for i in range(nk)]
    return [
        "",
        "",
        f"def {model}(k: Sequence[float]) -> Model:",
        f'    """The {model} rolling model\'s functions for the constants k of setup()."""',
        f"    {', '.join(names)} = k",
        "",
        *inner,
        "    return Model(accelerations, rhs, rk4, output_values, mu_req_sq)",
    ]


def generate() -> str:
    """The text of ``core/_generated.py``."""
    nk = len(_pymodel().consts)
    lines = [
        '"""GENERATED by maggibot.symbolic.codegen_python from maggibot.symbolic.derivation; do not edit.',
        "",
        "Regenerate with:  python -m maggibot.symbolic.codegen_python",
        "The float model's fast paths (used by maggibot.core.model.Dynamics), standard library only:",
        "setup() gives the constants k of a parameter set; <model>(k) the functions of a rolling",
        "model with k bound.  Symbols as in Giergiel & Zylski and maggibot.core.model; SI units.",
        '"""',
        "",
        "# ruff: noqa: E501",
        "",
        "from __future__ import annotations",
        "",
        "from collections.abc import Callable, Sequence",
        "from math import cos, hypot, sin, sqrt, tanh",
        "from typing import NamedTuple",
        "",
        "#: Rolling models, in the order of their Integer codes.",
        f"ROLLING_MODELS = ({', '.join(f'{n!r}' for n in ROLLING_MODELS)},)".replace("'", '"'),
        "#: Number of constants in k.",
        f"NK = {nk}",
        "",
        "",
        "class Model(NamedTuple):",
        '    """The functions of one rolling model for one parameter set."""',
        "",
        "    accelerations: Callable[[float, float, float, float], tuple[float, float]]",
        "    rhs: Callable[[Sequence[float], float, float], list[float]]",
        "    rk4: Callable[[Sequence[float], float, float, float, int], list[float]]",
        "    output_values: Callable[[Sequence[float], float, float], tuple[float, ...]]",
        "    mu_req_sq: Callable[[Sequence[float], float, float], tuple[float, float]]",
        "",
        "",
        *_setup(nk),
    ]
    for model in ROLLING_MODELS:
        lines += _rolling_law(model)
    for model in ROLLING_MODELS:
        lines += _factory(model, nk)
    lines += [
        "",
        "",
        "#: Per rolling model: the function of the parameters giving the rolling torques, the factory.",
        "ROLLING_TORQUES: dict[str, Callable[..., tuple[float, float]]] = {",
        *(f'    "{n}": rolling_torques_{n},' for n in ROLLING_MODELS),
        "}",
        "FACTORIES: dict[str, Callable[[Sequence[float]], Model]] = {",
        *(f'    "{n}": {n},' for n in ROLLING_MODELS),
        "}",
        "",
    ]
    return "\n".join(lines)


def write(path: Path = TARGET) -> Path:
    """Write the generated module; returns its path."""
    path.write_text(generate())
    return path


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m maggibot.symbolic.codegen_python", description=__doc__)
    ap.add_argument(
        "--out", type=Path, default=TARGET, help="output file (default: maggibot/core/_generated.py)"
    )
    args = ap.parse_args(argv)
    print(f"wrote {write(args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
