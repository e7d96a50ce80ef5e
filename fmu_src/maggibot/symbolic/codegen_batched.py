"""Generate the C tracking law of the compiled batched sweep core from the Python law.

``python -m maggibot.symbolic.codegen_batched`` rewrites ``fmu_src/native/maggi_control.h`` and
``maggi_lanes.h`` (checked in; a test asserts that regenerating gives the identical file).  There is no second
copy of the controller: :func:`maggibot.core.control_law.control_law` is *traced* with sympy
symbols (its ``cos``/``sin`` arguments map the robot's and the reference's headings onto the
symbols ``cb, sb, cr, sr``), and the resulting expressions are printed.  Sub-expressions of the
controller model's parameters and the gains only (the mass matrix, ``l1 / r``, ...) are hoisted
into constants ``kc[i]`` computed once per sweep (``maggi_control_setup``), so the per-sample
law (``maggi_control_law``) is a few dozen flops.  The robot model itself is the generated
``maggi_model.c`` (:mod:`maggibot.symbolic.codegen_c`); ``maggi_lanes.h`` (also rewritten here)
prints that file's right-hand side, the same expressions, for :data:`LANES` robots at once
with the constants structure-of-arrays, so the compiled core vectorises across robots.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace

import sympy as sp

from ..core.control_law import Gains, control_law
from ..core.params import Params

# native_src is a link to fmu_src/native in the checkout, the copied folder in a wheel
NATIVE_DIR = (Path(__file__).resolve().parent.parent / "native_src").resolve()
HEADER_NAME = "maggi_control.h"
LANES_NAME = "maggi_lanes.h"
#: The numpy solver's generated functions (a Python module of maggibot.numerics).
NUMPY_PATH = Path(__file__).resolve().parent.parent / "numerics" / "batched_generated.py"
#: Robots advanced together by the compiled core (one vector of doubles per state).
LANES = 8

#: Controller-model parameters, in the order of the ``mp[]`` argument of maggi_control_setup.
MODEL_FIELDS = tuple(f.name for f in dataclasses.fields(Params) if f.name not in ("rolling_model",))
#: Gains, in the order of the ``g[]`` argument of maggi_control_setup.
GAIN_FIELDS = tuple(f.name for f in dataclasses.fields(Gains))
#: Per-sample inputs of maggi_control_law, in order.
REF_INPUTS = ("xr", "yr", "cr", "sr", "vr", "wr", "ff1", "ff2")
ROBOT_INPUTS = ("xA", "yA", "cb", "sb", "alpha1_dot", "alpha2_dot", "i1", "i2")
OUTPUTS = ("M1", "M2", "i1_new", "i2_new")


def _traced() -> tuple[list[sp.Expr], set[sp.Symbol]]:
    """The law's four outputs, then the two torques of the held law (``Ts = 0``: the integrals
    do not move, what :meth:`~maggibot.core.control_law.TrackingController.step` uses while a
    torque is over the limit), as expressions, and the set of per-run constant symbols."""
    mp = {n: sp.Symbol(n, real=True) for n in MODEL_FIELDS}
    gs = {n: sp.Symbol(n, real=True) for n in GAIN_FIELDS}
    Ts = sp.Symbol("Ts", positive=True)
    ref = {n: sp.Symbol(n, real=True) for n in REF_INPUTS}
    rob = {n: sp.Symbol(n, real=True) for n in ROBOT_INPUTS}
    beta, beta_r = sp.symbols("beta beta_r", real=True)
    cosines = {beta: rob["cb"], beta_r: ref["cr"]}
    sines = {beta: rob["sb"], beta_r: ref["sr"]}

    def law(period: sp.Expr) -> list[sp.Expr]:
        out = control_law(
            cosines.__getitem__, sines.__getitem__, SimpleNamespace(**mp), SimpleNamespace(**gs),  # type: ignore[arg-type]
            (ref["xr"], ref["yr"], beta_r, ref["vr"], ref["wr"]), (ref["ff1"], ref["ff2"]),
            rob["xA"], rob["yA"], beta, rob["alpha1_dot"], rob["alpha2_dot"], rob["i1"], rob["i2"], period,
        )  # fmt: skip
        return [sp.sympify(e) for e in out]

    held = law(sp.S.Zero)
    if held[2:] != [rob["i1"], rob["i2"]]:
        raise ValueError("the law with Ts = 0 must hold the integrals")
    return [*law(Ts), *held[:2]], {*mp.values(), *gs.values(), Ts}


def _hoist(exprs: list[sp.Expr], consts: set[sp.Symbol]) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """Replace every maximal constant-only, non-trivial sub-expression by ``kc_i``."""
    table: dict[sp.Expr, sp.Symbol] = {}

    def walk(e: sp.Expr) -> sp.Expr:
        if e.is_Atom:
            if e.is_Symbol and e in consts:
                return hoisted(e)
            return e
        if e.free_symbols <= consts:
            return hoisted(e)
        if e.is_Add or e.is_Mul:  # split constant factors/terms off a mixed sum or product
            const_part = [a for a in e.args if a.free_symbols <= consts and not a.is_Number]
            rest = [walk(a) for a in e.args if not (a.free_symbols <= consts and not a.is_Number)]
            if const_part:
                rest.append(hoisted(e.func(*const_part)))
            return e.func(*rest, evaluate=False)
        return e.func(*(walk(a) for a in e.args))

    def hoisted(e: sp.Expr) -> sp.Symbol:
        if e not in table:
            table[e] = sp.Symbol(f"kc_{len(table)}")
        return table[e]

    reduced = [walk(e) for e in exprs]
    return reduced, list(table)


def _c(e: sp.Expr) -> str:
    return sp.ccode(e, standard="C99")


def _lanes() -> str:
    """maggi_lanes.h: the generated right-hand side of maggi_model.c (the same expressions,
    printed by :mod:`maggibot.symbolic.codegen_c` from the derivation) for LANES robots at once,
    constants structure-of-arrays ``K[i][l]`` (= ``maggi_consts.k[i]`` of robot l), so the
    compiler can vectorise across robots."""
    from . import codegen_c as cg

    m = cg._model()
    nk = len(m.consts)
    ksub = {sp.Symbol(f"k[{i}]", real=True): sp.Symbol(f"K[{i}][l]") for i in range(nk)}
    names = {cg.cb: "CB[l]", cg.sb: "SB[l]", cg.a1d: "A1[l]", cg.a2d: "A2[l]"}

    def locals_for(exprs: list[sp.Expr]) -> list[str]:
        used = set().union(*(e.free_symbols for e in exprs))
        return [f"        const double {s.name} = {src};" for s, src in names.items() if s in used]

    lines = [
        "/* maggi_lanes.h: the robot's right-hand side for MAGGI_LANES robots at once (GENERATED by",
        " * maggibot.symbolic.codegen_batched from the expressions of maggibot.symbolic.codegen_c, i.e.",
        " * the derivation; do not edit). Regenerate: python -m maggibot.symbolic.codegen_batched */",
        "#ifndef MAGGI_LANES_H",
        "#define MAGGI_LANES_H",
        "",
        "#include <math.h>",
        "",
        '#include "maggi_model.h"',
        "",
        f"#define MAGGI_LANES {LANES}",
        "",
        "/* Rolling torques R1, R2 [N.m] of the lanes; model: 0 paper, 1 smooth (one for all lanes). */",
        "static inline void maggi_rolling_lanes(int model, const double K[][MAGGI_LANES],",
        "                                       const double *restrict A1, const double *restrict A2,",
        "                                       double *restrict R1, double *restrict R2)",
        "{",
        "    int l;",
        "    (void)A1;",
        "    (void)A2;",
    ]
    for code, name in enumerate(cg.ROLLING_MODELS):
        r1, r2 = (e.xreplace(ksub) for e in m.rolling[name])
        kw = "if" if code == 0 else "} else if"
        lines += [
            f"    {kw} (model == {code}) {{ /* {name} */",
            "        for (l = 0; l < MAGGI_LANES; l++) {",
        ]
        lines += [f"    {x}" for x in locals_for([r1, r2])]
        lines += [f"            R1[l] = {cg._c(r1)};", f"            R2[l] = {cg._c(r2)};", "        }"]
    lines += ["    }", "}", ""]
    targets = [("DX0[l]", m.kin[0]), ("DX1[l]", m.kin[1]), ("DX2[l]", m.kin[2])]
    targets += [("DX5[l]", m.acc[0]), ("DX6[l]", m.acc[1])]
    targets = [(t, e.xreplace(ksub)) for t, e in targets]
    theta = [e for e in m.theta]
    lines += [
        "/* The derivatives of xA, yA, beta, alpha1_dot, alpha2_dot of the lanes (those of alpha1, alpha2",
        " * are the rates A1, A2) from cos/sin of beta CB, SB, the rates, the torques and the rolling",
        " * torques; as maggi_rhs_cs. */",
        "static inline void maggi_rhs_lanes(const double K[][MAGGI_LANES], const double *restrict CB,",
        "                                   const double *restrict SB, const double *restrict A1,",
        "                                   const double *restrict A2, const double *restrict MM1,",
        "                                   const double *restrict MM2, const double *restrict RR1,",
        "                                   const double *restrict RR2, double *restrict DX0,",
        "                                   double *restrict DX1, double *restrict DX2,",
        "                                   double *restrict DX5, double *restrict DX6)",
        "{",
        "    int l;",
        "    for (l = 0; l < MAGGI_LANES; l++) {",
    ]
    lines += locals_for([e for _, e in targets])
    tsub = {
        cg.M1: sp.Symbol("MM1[l]"),
        cg.M2: sp.Symbol("MM2[l]"),
        cg.R1: sp.Symbol("RR1[l]"),
        cg.R2: sp.Symbol("RR2[l]"),
    }
    lines += [f"        const double Theta{i + 1} = {cg._c(theta[i].xreplace(tsub))};" for i in range(2)]
    lines += cg._cse_block(targets, indent="        ")
    lines += ["    }", "}", ""]
    # the friction need: the contact forces T_P, T_10, T_20 (y[4..6] of maggi_outputs), then
    # mu_req_i^2 in them, as maggi_mu_req_sq
    iforce = [cg.DERIVED_NAMES.index(n) for n in ("T_P", "T_10", "T_20")]
    fnames = {sp.Symbol(f"y[{i}]", real=True): sp.Symbol(f"T{j}") for j, i in enumerate(iforce)}
    forces = [m.derived[i].xreplace(ksub) for i in iforce]
    if set().union(*(e.free_symbols for e in forces)) & {cg.cb, cg.sb}:
        raise ValueError("T_P, T_10, T_20 must not depend on beta along the constraints")
    fsub = {cg.a1dd: sp.Symbol("D1[l]"), cg.a2dd: sp.Symbol("D2[l]"), **tsub}
    lines += [
        "/* mu_req1^2, mu_req2^2 [-] of the lanes (the friction each wheel needs, squared; as",
        " * maggi_mu_req_sq) from the rates A1, A2, their derivatives D1, D2, the torques and the",
        " * rolling torques. */",
        "static inline void maggi_mu_req_sq_lanes(const double K[][MAGGI_LANES], const double *restrict A1,",
        "                                         const double *restrict A2, const double *restrict D1,",
        "                                         const double *restrict D2, const double *restrict MM1,",
        "                                         const double *restrict MM2, const double *restrict RR1,",
        "                                         const double *restrict RR2, double *restrict Q1,",
        "                                         double *restrict Q2)",
        "{",
        "    int l;",
        "    for (l = 0; l < MAGGI_LANES; l++) {",
    ]
    lines += locals_for(forces)
    ftargets = [(f"const double T{j}", e.xreplace(fsub)) for j, e in enumerate(forces)]
    lines += cg._cse_block(ftargets, prefix="f", indent="        ")
    squares = [e.xreplace(ksub).xreplace(fnames) for e in m.squares]
    lines += cg._cse_block([("Q1[l]", squares[0]), ("Q2[l]", squares[1])], prefix="g", indent="        ")
    lines += ["    }", "}", "", "#endif /* MAGGI_LANES_H */", ""]
    return "\n".join(lines)


def numpy_source() -> str:
    """``maggibot/numerics/batched_generated.py``: the numpy batched solver's equations, printed
    from the derivation with sympy's NumPy printer (what ``sympy.lambdify`` would build at run
    time): the mass-matrix entries (a, b, d) of the parameters, and the velocity terms split as
    h_i = C_i(params) * H_i(params, alpha1_dot, alpha2_dot) (C once per set, H per step), and
    the friction each wheel needs (``friction_use`` of the contact forces)."""
    from sympy.printing.numpy import NumPyPrinter

    from . import derivation as d

    f = d.maggi_form()
    params = list(d.PARAM_SYMBOLS)
    rates = [d.alpha1_d, d.alpha2_d]
    coeff, velocity = [], []
    for i in range(2):
        c, rest = sp.factor(f.h[i]).as_independent(*rates, as_Add=False)
        if not rest.free_symbols <= set(rates):  # not separable: keep it whole (C = 1)
            c, rest = sp.S.One, f.h[i]
        coeff.append(c)
        velocity.append(rest)
    pr = NumPyPrinter()
    names = [s.name for s in params]
    rate_names = ["alpha1_dot", "alpha2_dot"]
    sub = dict(zip(rates, sp.symbols(rate_names), strict=True))

    def body(exprs: list[sp.Expr]) -> str:
        return ", ".join(pr.doprint(sp.sympify(e).xreplace(sub)) for e in exprs)

    args = ", ".join(names)
    # friction use: mu_req1, mu_req2 of the contact forces (T_P does not depend on beta along
    # the constraints)
    T_P, T_10, T_20 = d.contact_forces()
    fu = d.friction_use()
    fsub = {d.T_P: T_P, d.T_10: T_10, d.T_20: T_20}
    fexprs = [fu.mu_req1.xreplace(fsub), fu.mu_req2.xreplace(fsub)]
    fargs = [*params, d.N1, d.N2, d.alpha1_d, d.alpha2_d, d.alpha1_dd, d.alpha2_dd, d.M1, d.M2, d.R1, d.R2]
    if set().union(*(e.free_symbols for e in fexprs)) - set(fargs):
        raise ValueError("friction use depends on more than the arguments")
    lines = [
        '"""The numpy batched solver\'s equations (GENERATED by maggibot.symbolic.codegen_batched from',
        "maggibot.symbolic.derivation.maggi_form(); do not edit).  Regenerate:",
        "python -m maggibot.symbolic.codegen_batched",
        '"""',
        "",
        "# ruff: noqa",
        "from __future__ import annotations",
        "",
        "from typing import Any",
        "",
        "import numpy",
        "",
        "#: The parameters, in the order of the functions' arguments.",
        f"PARAM_NAMES = ({', '.join(f'{n!r}' for n in names)},)".replace("'", '"'),
        "",
        "",
        "def mass(*p: Any) -> list[Any]:",
        '    """Mass-matrix entries (a, b, d) [kg.m2] of the parameters (PARAM_NAMES order)."""',
        f"    {args} = p",
        f"    return [{body([f.M[0, 0], f.M[0, 1], f.M[1, 1]])}]",
        "",
        "",
        "def coefficients(*p: Any) -> list[Any]:",
        '    """C_i of the velocity terms h_i = C_i H_i, of the parameters."""',
        f"    {args} = p",
        f"    return [{body(coeff)}]",
        "",
        "",
        "def velocity(*a: Any) -> list[Any]:",
        '    """H_i of the velocity terms, of the parameters and the wheel rates [rad/s]."""',
        f"    {args}, alpha1_dot, alpha2_dot = a",
        f"    return [{body(velocity)}]",
        "",
        "",
        "def friction(*a: Any) -> list[Any]:",
        '    """(mu_req1, mu_req2) [-] of the parameters, N1, N2 [N], the wheel rates [rad/s] and',
        '    accelerations [rad/s2], the torques and the rolling torques [N.m]."""',
        f"    {', '.join(s.name for s in fargs)} = a",
        f"    return [{', '.join(pr.doprint(e) for e in fexprs)}]",
        "",
    ]
    return "\n".join(lines)


def generate() -> dict[str, str]:
    """The generated file's text by file name."""
    exprs, consts = _traced()
    reduced, kexprs = _hoist(exprs, consts)
    nk = len(kexprs)
    lines = [
        "/* maggi_control.h: the tracking law for the compiled batched sweep core (GENERATED by",
        " * maggibot.symbolic.codegen_batched by tracing maggibot.core.control_law.control_law;",
        " * do not edit).",
        " * Regenerate: python -m maggibot.symbolic.codegen_batched */",
        "#ifndef MAGGI_CONTROL_H",
        "#define MAGGI_CONTROL_H",
        "",
        "#include <math.h>",
        "",
        f"#define MAGGI_CONTROL_NK {nk}",
        f"#define MAGGI_CONTROL_NMP {len(MODEL_FIELDS)}",
        f"#define MAGGI_CONTROL_NG {len(GAIN_FIELDS)}",
        "",
        f"/* Constants of one controller: mp[] = {{{', '.join(MODEL_FIELDS)}}} (the controller's model),",
        f" * g[] = {{{', '.join(GAIN_FIELDS)}}}, Ts [s] the sample period. */",
        "static void maggi_control_setup(const double mp[MAGGI_CONTROL_NMP],",
        "                                const double g[MAGGI_CONTROL_NG], double Ts,",
        "                                double kc[MAGGI_CONTROL_NK])",
        "{",
    ]
    used = {s.name for e in kexprs for s in e.free_symbols}
    lines += [f"    const double {n} = mp[{i}];" for i, n in enumerate(MODEL_FIELDS) if n in used]
    lines += [f"    const double {n} = g[{i}];" for i, n in enumerate(GAIN_FIELDS) if n in used]
    lines += [] if "Ts" in used else ["    (void)Ts;"]
    lines += [f"    kc[{i}] = {_c(e)};" for i, e in enumerate(kexprs)]
    lines += [
        "}",
        "",
        "/* One sample: reference (xr, yr, cos/sin of its heading cr, sr, vr, wr = beta_dot_r, feed-forward",
        " * torques ff1, ff2), measured pose (xA, yA, cos/sin of beta cb, sb) and wheel rates, integrals",
        " * i1, i2, torque limit M_max [N.m] -> torques M1, M2 [N.m] and the new integrals.  As",
        " * TrackingController.step: while a torque would exceed M_max the integrals hold (the law with",
        " * Ts = 0), and the torques are clipped to +-M_max (TrackingController.limit; NaN stays NaN). */",
        "static inline void maggi_control_law(const double *restrict kc,",
        f"    {', '.join(f'double {n}' for n in REF_INPUTS)},",
        f"    {', '.join(f'double {n}' for n in ROBOT_INPUTS)}, double M_max,",
        "    double *restrict out)",
        "{",
    ]
    ksub = {sp.Symbol(f"kc_{i}"): sp.Symbol(f"kc[{i}]") for i in range(nk)}
    repl, red = sp.cse([e.xreplace(ksub) for e in reduced], symbols=sp.numbered_symbols("c"))
    lines += [f"    const double {s} = {_c(v)};" for s, v in repl]
    lines += [f"    double {name} = {_c(e)};" for name, e in zip(OUTPUTS, red[:4], strict=True)]
    lines += [
        "    if (fabs(M1) > M_max || fabs(M2) > M_max) { /* saturated: hold the integrals (anti-windup) */",
        f"        M1 = {_c(red[4])};",
        f"        M2 = {_c(red[5])};",
        "        i1_new = i1;",
        "        i2_new = i2;",
        "    }",
        "    M1 = -M_max > M1 ? -M_max : M1; /* min(max(M, -M_max), M_max) as in Python */",
        "    M2 = -M_max > M2 ? -M_max : M2;",
        "    out[0] = M_max < M1 ? M_max : M1;",
        "    out[1] = M_max < M2 ? M_max : M2;",
        "    out[2] = i1_new;",
        "    out[3] = i2_new;",
    ]
    lines += ["}", "", "#endif /* MAGGI_CONTROL_H */", ""]
    return {HEADER_NAME: "\n".join(lines), LANES_NAME: _lanes()}


def write(out_dir: Path = NATIVE_DIR) -> list[Path]:
    """Write the generated file into ``out_dir``; returns its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in generate().items():
        path = out_dir / name
        path.write_text(text)
        paths.append(path)
    NUMPY_PATH.write_text(numpy_source())
    paths.append(NUMPY_PATH)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m maggibot.symbolic.codegen_batched", description=__doc__)
    ap.add_argument("--out", type=Path, default=NATIVE_DIR, help="output folder (default: fmu_src/native)")
    args = ap.parse_args(argv)
    for path in write(args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
