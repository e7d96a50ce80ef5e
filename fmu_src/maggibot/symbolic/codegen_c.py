"""Generate the native FMU's C model core from the sympy derivation.

``python -m maggibot.symbolic.codegen_c`` rewrites ``fmu_src/native/generated/maggi_model.h`` and
``fmu_src/native/generated/maggi_model.c`` (apart from the hand-written FMI glue
``fmu_src/native/maggi_fmi2.c``); both are checked in and a test asserts that regenerating
gives identical files.  Nothing here is physics: the equations come from
:func:`maggibot.symbolic.derivation.maggi_form` (Maggi's equations), the contact forces from the
Lagrange operator of :func:`maggibot.symbolic.derivation.kinetic_energy_5` along the constraints, the
parameter rules from :class:`maggibot.core.params.Params` metadata and the variable table from
:mod:`maggibot.core.variables`.  The rolling models (paper: R = N f; smooth: N f tanh(alpha_dot /
rolling_eps)) are :func:`maggibot.symbolic.derivation.rolling_torques`, the smooth model's
stiffness bound :func:`maggibot.symbolic.derivation.smooth_stiffness`.

Every expression is split into a polynomial in the state-dependent quantities whose
coefficients depend on parameters only; those coefficients become constants ``k[i]``
computed once per parameter set (``maggi_setup``), so the right-hand side costs a few dozen
flops plus one sine/cosine pair (``maggi_rhs_cs`` takes that pair from the caller, so the RK4
stepper of the glue can get the stage headings' pair from one libm call per sub-step).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
from collections.abc import Sequence
from functools import cache
from pathlib import Path

import sympy as sp

from ..core.model import DERIVED_NAMES, STATE_NAMES
from ..core.params import ROLLING_MODELS, Params
from ..core.variables import VARIABLES
from . import derivation as d

#: Where the generated files live (source tree).
# native_src is a link to fmu_src/native in the checkout, the copied folder in a wheel
NATIVE_DIR = (Path(__file__).resolve().parent.parent / "native_src").resolve()
#: The folder of the generated files, beside the FMI glue.
GENERATED_DIR = NATIVE_DIR / "generated"
HEADER_NAME = "maggi_model.h"
SOURCE_NAME = "maggi_model.c"

_REAL_FIELDS = tuple(f.name for f in dataclasses.fields(Params) if f.name != "rolling_model")
_PSYM = {name: sp.Symbol(name, real=True) for name in _REAL_FIELDS}
# the derivation's symbols carry assumptions; map them onto plain parameter symbols
_DERIV_PARAMS = {s: _PSYM[s.name] for s in (*d.PARAM_SYMBOLS, *d.ROLLING_SYMBOLS)}
_INV = sp.symbols("i11 i12 i21 i22", real=True)
_CONST_INPUTS = frozenset(_PSYM.values()) | frozenset(_INV)

cb, sb = sp.symbols("cb sb", real=True)  # cos(beta), sin(beta)
R1, R2 = sp.symbols("R1 R2", real=True)
a1d, a2d = sp.symbols("alpha1_dot alpha2_dot", real=True)
a1dd, a2dd = sp.symbols("alpha1_ddot alpha2_ddot", real=True)
M1, M2 = sp.symbols("M1 M2", real=True)
beta = sp.Symbol("beta", real=True)
THETA = sp.symbols("Theta1 Theta2", real=True)


def _plain(e: sp.Expr) -> sp.Expr:
    """Derivation symbols -> plain symbols; cos/sin(beta) -> cb, sb."""
    sub: dict[sp.Basic, sp.Basic] = dict(_DERIV_PARAMS)
    sub.update({d.alpha1_d: a1d, d.alpha2_d: a2d, d.alpha1_dd: a1dd, d.alpha2_dd: a2dd})
    sub.update({d.M1: M1, d.M2: M2, d.R1: R1, d.R2: R2, d.beta: beta})
    e = sp.sympify(e).xreplace(sub)
    return e.xreplace({sp.cos(beta): cb, sp.sin(beta): sb})


class _Consts:
    """Parameter-only coefficients, deduplicated, as symbols k[0], k[1], ..."""

    def __init__(self) -> None:
        self.exprs: list[sp.Expr] = []
        self._index: dict[sp.Expr, int] = {}

    def const(self, e: sp.Expr) -> sp.Expr:
        e = sp.factor(sp.cancel(e))
        if e.is_Number:
            return e
        sign = 1
        if e.could_extract_minus_sign():
            e, sign = -e, -1
        if e not in self._index:
            self._index[e] = len(self.exprs)
            self.exprs.append(e)
        return sign * sp.Symbol(f"k[{self._index[e]}]", real=True)

    def hoisted(self, e: sp.Expr, gens: Sequence[sp.Symbol]) -> sp.Expr:
        """e as a polynomial in gens and in functions of gens (their arguments hoisted too)."""
        calls = sorted(e.atoms(sp.Function), key=sp.default_sort_key)
        dummies = [sp.Dummy() for _ in calls]
        inner = [type(f)(*(self.poly(a, gens) for a in f.args)) for f in calls]
        out = self.poly(e.xreplace(dict(zip(calls, dummies, strict=True))), [*dummies, *gens])
        return out.xreplace(dict(zip(dummies, inner, strict=True)))

    def raw(self, e: sp.Expr) -> sp.Expr:
        """A parameter-only constant registered as it is (e.g. a Piecewise), as k[i]."""
        if e not in self._index:
            self._index[e] = len(self.exprs)
            self.exprs.append(e)
        return sp.Symbol(f"k[{self._index[e]}]", real=True)

    def poly(self, e: sp.Expr, gens: Sequence[sp.Symbol]) -> sp.Expr:
        """e as a polynomial in gens with hoisted coefficients."""
        p = sp.Poly(sp.expand(e), *gens)
        out = sp.S.Zero
        for monom, coeff in p.terms():
            if coeff.free_symbols - _CONST_INPUTS:
                raise ValueError(f"coefficient {coeff} is not parameter-only")
            term = self.const(coeff)
            for g, k in zip(gens, monom, strict=True):
                term *= g**k
            out += term
        return out


@dataclasses.dataclass(frozen=True)
class _Model:
    M: sp.Matrix  # mass matrix, plain parameter symbols
    kin: list[sp.Expr]  # xA_dot, yA_dot, beta_dot (polynomials in k, cb, sb, rates)
    acc: list[sp.Expr]  # alpha1_ddot, alpha2_ddot, in terms of THETA
    theta: list[sp.Expr]  # Theta1, Theta2 in M1, M2, R1, R2
    rolling: dict[str, tuple[sp.Expr, sp.Expr]]
    derived: list[sp.Expr]  # DERIVED_NAMES, in terms of acc symbols a1dd, a2dd
    friction: list[sp.Expr]  # mu_req1, mu_req2, slip_margin1, slip_margin2 in T_P, T_10, T_20
    squares: list[sp.Expr]  # mu_req1^2, mu_req2^2 in T_P, T_10, T_20 (the slip test: > mu^2)
    consts: list[sp.Expr]


@cache
def _model() -> _Model:
    f = d.maggi_form()
    M = f.M.applyfunc(_plain)
    if M.free_symbols - frozenset(_PSYM.values()) or sp.simplify(M - M.T) != sp.zeros(2, 2):
        raise ValueError("mass matrix must be constant and symmetric")
    k = _Consts()
    rates = [a1d, a2d]
    # kinematics (2.5): q_dot = C^T e_dot
    qd = (d.maggi_coefficients().T * sp.Matrix([d.alpha1_d, d.alpha2_d])).applyfunc(_plain)
    kin = [k.poly(qd[i], [cb, sb, *rates]) for i in range(3)]
    # accelerations: M e_ddot = Theta - h, with M^-1 = [[i11, i12], [i21, i22]] from maggi_setup
    Minv = sp.Matrix([[_INV[0], _INV[1]], [_INV[2], _INV[3]]])
    # generalised forces Theta (2.3) computed first, as Theta1, Theta2
    theta = [_plain(f.Theta[i]) for i in range(2)]
    rhs = (sp.Matrix(THETA) - f.h.applyfunc(_plain)).applyfunc(sp.expand)
    accx = Minv * rhs
    acc = [k.poly(accx[i], [*THETA, *rates]) for i in range(2)]
    # rolling resistance (derivation.rolling_torques)
    P = _PSYM
    rolling: dict[str, tuple[sp.Expr, sp.Expr]] = {}
    for name in ROLLING_MODELS:
        law = d.rolling_torques(name)
        rolling[name] = (k.hoisted(_plain(law[0]), rates), k.hoisted(_plain(law[1]), rates))
    # contact forces: the Lagrange operator along the constraints, L = Q + A^T [T_P, T_10, T_20]
    E5 = d.kinetic_energy_5()
    L = d.lagrange_operator(E5, d.q5, d.qd5, d.qdd5).subs(d._constrained_substitution())
    L = L.applyfunc(lambda e: _plain(sp.expand(e)))
    lam1, lam2 = L[0], L[1]
    T_P = sp.expand(-sb * lam1 + cb * lam2).subs(sb**2, 1 - cb**2)
    T_10 = (M1 - R1 - L[3]) / P["r"]
    T_20 = (M2 - R2 - L[4]) / P["r"]
    # kinetic energy along the constraints
    C = d.maggi_coefficients()
    qd5 = C.T * sp.Matrix([d.alpha1_d, d.alpha2_d])
    Ec = _plain(sp.expand(E5.subs({d.qd5[i]: qd5[i] for i in range(3)})))
    Ec = sp.expand(Ec).subs(sb**2, 1 - cb**2)
    out_gens = [cb, sb, *rates, a1dd, a2dd, M1, M2, R1, R2]
    derived = [
        sp.Symbol("dx[2]"),
        k.poly(sp.expand(qd[0] * cb + qd[1] * sb).subs(sb**2, 1 - cb**2), out_gens),
        a1dd,
        a2dd,
        k.poly(T_P, out_gens),
        k.poly(T_10, out_gens),
        k.poly(T_20, out_gens),
        k.poly(lam1, out_gens),
        k.poly(lam2, out_gens),
        k.poly(Ec, out_gens),
    ]
    # friction use (derivation.friction_use) from the contact forces, as symbols T_P, T_10, T_20
    fu = d.friction_use()
    # T_P, T_10, T_20 are y[4], y[5], y[6] of maggi_outputs (DERIVED_NAMES order)
    tp, t10, t20 = (sp.Symbol(f"y[{DERIVED_NAMES.index(n)}]", real=True) for n in ("T_P", "T_10", "T_20"))
    fsub = {d.T_P: tp, d.T_10: t10, d.T_20: t20, d.N1: P["N1"], d.N2: P["N2"], d.mu: P["mu"]}
    squares = [sp.expand(e.xreplace(fsub) ** 2) for e in (fu.mu_req1, fu.mu_req2)]
    squares = [k.poly(e, [tp, t10, t20]) for e in squares]
    mu_req = [sp.sqrt(e) for e in squares]
    # slip_margin = a - b mu_req, the Piecewise in mu hoisted into two constants
    req = sp.Symbol("mu_req", nonnegative=True)
    pw = d.slip_margin(req).xreplace({d.mu: P["mu"]})
    pieces = [(sp.expand(e), c) for e, c in pw.args]
    a = k.raw(sp.Piecewise(*[(e.subs(req, 0), c) for e, c in pieces]))
    b = k.raw(sp.Piecewise(*[(-e.diff(req), c) for e, c in pieces]))
    yname = [sp.Symbol(f"y[{DERIVED_NAMES.index(n)}]", real=True) for n in ("mu_req1", "mu_req2")]
    friction = [*mu_req, a - b * yname[0], a - b * yname[1]]
    derived += friction
    if len(derived) != len(DERIVED_NAMES):
        raise ValueError("maggi_outputs must give every name of model.DERIVED_NAMES")
    return _Model(M, kin, acc, theta, rolling, derived, friction, squares, k.exprs)


def smooth_stiffness() -> sp.Expr:
    """derivation.smooth_stiffness in plain parameter symbols and M^-1 = [[i11, i12], [i21, i22]]."""
    return _plain(d.smooth_stiffness(sp.Matrix(2, 2, _INV)))


def _c(e: sp.Expr) -> str:
    return sp.ccode(e, standard="C99")


def _locals(exprs: Sequence[sp.Expr], names: dict[str, str], indent: str = "    ") -> list[str]:
    """``const double s = <source>;`` for each symbol in ``names`` used by ``exprs``."""
    used = set().union(*(sp.sympify(e).free_symbols for e in exprs)) if exprs else set()
    used_names = {s.name for s in used}
    return [f"{indent}const double {n} = {src};" for n, src in names.items() if n in used_names]


def _cse_block(targets: Sequence[tuple[str, sp.Expr]], prefix: str = "t", indent: str = "    ") -> list[str]:
    """C assignments for ``target = expr`` with common subexpressions shared."""
    exprs = [e for _, e in targets]
    repl, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix), optimizations="basic")
    lines = [f"{indent}const double {s} = {_c(v)};" for s, v in repl]
    lines += [f"{indent}{t} = {_c(e)};" for (t, _), e in zip(targets, reduced, strict=True)]
    return lines


def _header(guid: str, nk: int) -> str:
    nv = len(VARIABLES)
    lines = [
        "/* maggi_model.h: the robot's equations (GENERATED by maggibot.symbolic.codegen_c; do not edit).",
        " * Regenerate with:  python -m maggibot.symbolic.codegen_c",
        " * Symbols as in Giergiel & Zylski and maggibot.core.model; SI units. */",
        "#ifndef MAGGI_MODEL_H",
        "#define MAGGI_MODEL_H",
        "",
        "#include <stddef.h>",
        "",
        f'#define MAGGI_GUID "{guid}"',
        f"#define MAGGI_NV {nv}        /* variables of the contract, vr = 0 .. MAGGI_NV-1 */",
        f"#define MAGGI_NX {len(STATE_NAMES)}         /* continuous states */",
        f"#define MAGGI_NY {len(DERIVED_NAMES)}        /* derived outputs of maggi_outputs */",
        f"#define MAGGI_NK {nk}        /* parameter-only constants of maggi_setup */",
        "",
        "/* value references (maggibot.core.variables) */",
        "enum maggi_vr {",
    ]
    lines += [f"    MAGGI_VR_{v.name} = {v.vr}," for v in VARIABLES]
    lines += [
        "};",
        "/* the native FMU's two extra local variables: der(xA), der(yA) (maggibot.fmus.native) */",
        "#define MAGGI_VR_der_xA (MAGGI_NV + 0)",
        "#define MAGGI_VR_der_yA (MAGGI_NV + 1)",
        "",
        "/* index of each derived output in maggi_outputs' y[] */",
        *(f"#define MAGGI_Y_{n} {i}" for i, n in enumerate(DERIVED_NAMES)),
        "",
        "/* causality and type of each value reference */",
        "enum maggi_causality { MAGGI_INPUT, MAGGI_PARAMETER, MAGGI_OUTPUT };",
        "enum maggi_type { MAGGI_REAL, MAGGI_INTEGER };",
        "extern const char *const maggi_name[MAGGI_NV];",
        "extern const char *const maggi_unit[MAGGI_NV];",
        "extern const unsigned char maggi_causality[MAGGI_NV];",
        "extern const unsigned char maggi_type[MAGGI_NV];",
        "extern const double maggi_start[MAGGI_NV];",
        "/* vr of the initial-state parameters xA_0 .. and of the state outputs xA .., in state order */",
        "extern const unsigned int maggi_vr_state0[MAGGI_NX];",
        "extern const unsigned int maggi_vr_state[MAGGI_NX];",
        "/* vr of the derived outputs, in the order of maggi_outputs' y[] */",
        "extern const unsigned int maggi_vr_derived[MAGGI_NY];",
        "",
        "/* Parameters (maggibot.core.params.Params). rolling_model: 0 = paper, 1 = smooth. */",
        "typedef struct {",
    ]
    lines += [f"    double {n};" for n in _REAL_FIELDS]
    lines += [
        "    int rolling_model;",
        "} maggi_params;",
        "",
        "/* Constants computed once per parameter set by maggi_setup. */",
        "typedef struct {",
        "    double k[MAGGI_NK];",
        "    int rolling_model;",
        "    double stiffness; /* smooth model: bound of |d alpha_ddot / d alpha_dot| from the tanh [1/s] */",
        "} maggi_consts;",
        "",
        "/* Parameters from the values of the variables (indexed by vr). */",
        "void maggi_params_from_values(const double value[MAGGI_NV], int rolling_model, maggi_params *p);",
        "/* 0 if p is physical; else -1 and a message naming the parameter (core.params.validate). */",
        "int maggi_check_params(const maggi_params *p, char *msg, size_t msg_size);",
        "/* Constants of a (checked) parameter set. */",
        "void maggi_setup(const maggi_params *p, maggi_consts *c);",
        "/* dx = f(x, M1, M2): x = [xA, yA, beta, alpha1, alpha2, alpha1_dot, alpha2_dot]. */",
        "void maggi_rhs(const maggi_consts *c, const double x[MAGGI_NX], double M1, double M2,",
        "               double dx[MAGGI_NX]);",
        "/* The same with cb = cos(beta), sb = sin(beta) supplied by the caller (x[2] is not read). */",
        "void maggi_rhs_cs(const maggi_consts *c, const double x[MAGGI_NX], double cb, double sb,",
        "                  double M1, double M2, double dx[MAGGI_NX]);",
        f"/* y = [{', '.join(DERIVED_NAMES)}]. */",
        "void maggi_outputs(const maggi_consts *c, const double x[MAGGI_NX], double M1, double M2,",
        "                   double y[MAGGI_NY]);",
        "/* The same with cb, sb = cos, sin of x[2] and dx = maggi_rhs_cs(x) supplied by the caller. */",
        "void maggi_outputs_cs(const maggi_consts *c, const double x[MAGGI_NX], double cb, double sb,",
        "                      double M1, double M2, const double dx[MAGGI_NX], double y[MAGGI_NY]);",
        "/* q = [mu_req1^2, mu_req2^2] from x, the torques and dx = maggi_rhs(x): wheel i slips when",
        " * q[i] > mu^2 (slip_margin_i < 0, also for mu = 0); the cheap test of the slip check. */",
        "void maggi_mu_req_sq(const maggi_consts *c, const double x[MAGGI_NX], double M1, double M2,",
        "                     const double dx[MAGGI_NX], double q[2]);",
        "",
        "#endif /* MAGGI_MODEL_H */",
        "",
    ]
    return "\n".join(lines)


def _c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _source(m: _Model) -> str:
    out = [
        "/* maggi_model.c: the robot's equations (GENERATED by maggibot.symbolic.codegen_c from",
        " * maggibot.symbolic.derivation.maggi_form(); do not edit).",
        " * Regenerate: python -m maggibot.symbolic.codegen_c */",
        '#include "maggi_model.h"',
        "",
        "#include <math.h>",
        "#include <stdio.h>",
        "",
    ]
    by = {v.name: v for v in VARIABLES}
    out.append("const char *const maggi_name[MAGGI_NV] = {")
    out += [f"    {_c_string(v.name)}," for v in VARIABLES]
    out += ["};", "const char *const maggi_unit[MAGGI_NV] = {"]
    out += [f"    {_c_string(v.unit)}," for v in VARIABLES]
    out += ["};", "const unsigned char maggi_causality[MAGGI_NV] = {"]
    caus = {"input": "MAGGI_INPUT", "parameter": "MAGGI_PARAMETER", "output": "MAGGI_OUTPUT"}
    out += [f"    {caus[v.causality]}, /* {v.name} */" for v in VARIABLES]
    out += ["};", "const unsigned char maggi_type[MAGGI_NV] = {"]
    out += [f"    {'MAGGI_REAL' if v.type == 'Real' else 'MAGGI_INTEGER'}, /* {v.name} */" for v in VARIABLES]
    out += ["};", "const double maggi_start[MAGGI_NV] = {"]
    out += [f"    {float(v.start or 0.0)!r}, /* {v.name} */" for v in VARIABLES]
    out += ["};"]
    out.append(
        "const unsigned int maggi_vr_state0[MAGGI_NX] = {"
        + ", ".join(f"MAGGI_VR_{s}_0" for s in STATE_NAMES)
        + "};"
    )
    out.append(
        "const unsigned int maggi_vr_state[MAGGI_NX] = {"
        + ", ".join(f"MAGGI_VR_{s}" for s in STATE_NAMES)
        + "};"
    )
    out.append(
        "const unsigned int maggi_vr_derived[MAGGI_NY] = {"
        + ", ".join(f"MAGGI_VR_{n}" for n in DERIVED_NAMES)
        + "};"
    )
    out += [
        "",
        "void maggi_params_from_values(const double value[MAGGI_NV], int rolling_model, maggi_params *p)",
        "{",
    ]
    out += [f"    p->{n} = value[MAGGI_VR_{n}];" for n in _REAL_FIELDS if n in by]
    out += ["    p->rolling_model = rolling_model;", "}", ""]
    # parameter rules (Params field metadata)
    out += ["int maggi_check_params(const maggi_params *p, char *msg, size_t msg_size)", "{"]
    out += [
        "    if (p->rolling_model < 0 || p->rolling_model > 1) {",
        '        snprintf(msg, msg_size, "parameter rolling_model=%d: must be one of 0 (paper), 1 (smooth)",',
        "                 p->rolling_model);",
        "        return -1;",
        "    }",
    ]
    for f in dataclasses.fields(Params):
        if f.name == "rolling_model":
            continue
        rule, unit = f.metadata["rule"], f.metadata["unit"]
        out += [
            f"    if (!isfinite(p->{f.name})) {{",
            f'        snprintf(msg, msg_size, "parameter {f.name}=%.17g: must be finite", p->{f.name});',
            "        return -1;",
            "    }",
        ]
        cond = {"positive": ">", "nonneg": ">="}.get(rule)
        if cond:
            unit_text = "" if unit == "1" else f" {unit}"  # "1": dimensionless
            text = f"parameter {f.name}=%.17g{unit_text}: must be {cond} 0"
            out += [
                f"    if (!(p->{f.name} {cond} 0.0)) {{",
                f'        snprintf(msg, msg_size, "{text}", p->{f.name});',
                "        return -1;",
                "    }",
            ]
    mnames = {n: f"p->{n}" for n in _REAL_FIELDS}
    Mlist = [m.M[0, 0], m.M[0, 1], m.M[1, 1]]
    out += _locals(Mlist, mnames)
    out += ["    double a, b, dd;"]
    out += _cse_block(list(zip(("a", "b", "dd"), Mlist, strict=True)))
    out += [
        "    if (!(a > 0.0 && a * dd - b * b > 0.0 && isfinite(a * dd - b * b))) {",
        "        snprintf(msg, msg_size,",
        '                 "mass matrix [[%.6g, %.6g], [%.6g, %.6g]] is not positive definite",',
        "                 a, b, b, dd);",
        "        return -1;",
        "    }",
        "    return 0;",
        "}",
        "",
    ]
    # setup
    out += ["void maggi_setup(const maggi_params *p, maggi_consts *c)", "{"]
    Mall = [m.M[0, 0], m.M[0, 1], m.M[1, 0], m.M[1, 1]]
    out += _locals(Mall + m.consts, mnames)
    out += ["    double M11, M12, M21, M22;"]
    out += _cse_block(list(zip(("M11", "M12", "M21", "M22"), Mall, strict=True)))
    out += [
        "    const double det = M11 * M22 - M12 * M21;",
        "    const double i11 = M22 / det, i12 = -M12 / det, i21 = -M21 / det, i22 = M11 / det;",
        "    (void)i11; (void)i12; (void)i21; (void)i22;",
    ]
    out += _cse_block([(f"c->k[{i}]", e) for i, e in enumerate(m.consts)], prefix="u")
    out += _cse_block([("c->stiffness", smooth_stiffness())], prefix="v")
    out += ["    c->rolling_model = p->rolling_model;", "}", ""]
    # rolling
    out += [
        "static void maggi_rolling(const maggi_consts *c, double alpha1_dot, double alpha2_dot,",
        "                          double *R1, double *R2)",
        "{",
        "    const double *k = c->k;",
    ]
    for code, name in enumerate(ROLLING_MODELS):
        r1, r2 = m.rolling[name]
        kw = "if" if code == 0 else "} else if"
        out += [f"    {kw} (c->rolling_model == {code}) {{ /* {name} */"]
        out += [f"        *R1 = {_c(r1)};", f"        *R2 = {_c(r2)};"]
    out += ["    } else {", "        *R1 = NAN;", "        *R2 = NAN;", "    }"]
    used = set().union(*(e.free_symbols for pair in m.rolling.values() for e in pair))
    for s in (a1d, a2d):
        if s not in used:
            out.append(f"    (void){s.name};")
    out += ["}", ""]
    # rhs
    targets = [("dx[0]", m.kin[0]), ("dx[1]", m.kin[1]), ("dx[2]", m.kin[2])]
    targets += [("dx[3]", a1d), ("dx[4]", a2d), ("dx[5]", m.acc[0]), ("dx[6]", m.acc[1])]
    out += [
        "void maggi_rhs_cs(const maggi_consts *c, const double x[MAGGI_NX], double cb, double sb,",
        "                  double M1, double M2, double dx[MAGGI_NX])",
        "{",
        "    const double *k = c->k;",
    ]
    out += _locals([e for _, e in targets], {"alpha1_dot": "x[5]", "alpha2_dot": "x[6]"})
    out += ["    double R1, R2;", "    maggi_rolling(c, alpha1_dot, alpha2_dot, &R1, &R2);"]
    out += [f"    const double Theta{i + 1} = {_c(m.theta[i])};" for i in range(2)]
    out += _cse_block(targets)
    out += ["}", ""]
    out += [
        "void maggi_rhs(const maggi_consts *c, const double x[MAGGI_NX], double M1, double M2,",
        "               double dx[MAGGI_NX])",
        "{",
        "    maggi_rhs_cs(c, x, cos(x[2]), sin(x[2]), M1, M2, dx);",
        "}",
        "",
    ]
    # outputs
    nf = len(m.friction)
    main = m.derived[: len(m.derived) - nf]
    out += [
        "void maggi_outputs_cs(const maggi_consts *c, const double x[MAGGI_NX], double cb, double sb,",
        "                      double M1, double M2, const double dx[MAGGI_NX], double y[MAGGI_NY])",
        "{",
        "    const double *k = c->k;",
    ]
    out += _locals(main, {"alpha1_dot": "x[5]", "alpha2_dot": "x[6]"})
    out += ["    const double alpha1_ddot = dx[5], alpha2_ddot = dx[6];"]
    out += ["    double R1, R2;", "    maggi_rolling(c, alpha1_dot, alpha2_dot, &R1, &R2);"]
    out += _cse_block([(f"y[{i}]", e) for i, e in enumerate(main)])
    # friction use from the contact forces just computed (y[...] read back, so separate blocks)
    out += ["    /* friction use: mu_req1, mu_req2, then slip_margin1, slip_margin2 */"]
    first = len(main)
    out += _cse_block([(f"y[{first + i}]", e) for i, e in enumerate(m.friction[:2])], prefix="f")
    out += _cse_block([(f"y[{first + 2 + i}]", e) for i, e in enumerate(m.friction[2:])], prefix="g")
    out += ["}", ""]
    # the slip test: squares of mu_req from the contact forces alone
    iforce = [DERIVED_NAMES.index(n) for n in ("T_P", "T_10", "T_20")]
    forces = [m.derived[i] for i in iforce]
    if set().union(*(e.free_symbols for e in forces)) & {cb, sb}:
        raise ValueError("T_P, T_10, T_20 must not depend on beta along the constraints")
    out += [
        "void maggi_mu_req_sq(const maggi_consts *c, const double x[MAGGI_NX], double M1, double M2,",
        "                     const double dx[MAGGI_NX], double q[2])",
        "{",
        "    const double *k = c->k;",
        "    double y[MAGGI_NY];",
    ]
    out += _locals(forces, {"alpha1_dot": "x[5]", "alpha2_dot": "x[6]"})
    out += ["    const double alpha1_ddot = dx[5], alpha2_ddot = dx[6];"]
    out += ["    double R1, R2;", "    maggi_rolling(c, alpha1_dot, alpha2_dot, &R1, &R2);"]
    out += _cse_block([(f"y[{i}]", e) for i, e in zip(iforce, forces, strict=True)])
    out += _cse_block([(f"q[{i}]", e) for i, e in enumerate(m.squares)], prefix="f")
    out += ["}", ""]
    out += [
        "void maggi_outputs(const maggi_consts *c, const double x[MAGGI_NX], double M1, double M2,",
        "                   double y[MAGGI_NY])",
        "{",
        "    double dx[MAGGI_NX];",
        "    const double cb = cos(x[2]), sb = sin(x[2]);",
        "    maggi_rhs_cs(c, x, cb, sb, M1, M2, dx);",
        "    maggi_outputs_cs(c, x, cb, sb, M1, M2, dx, y);",
        "}",
        "",
    ]
    return "\n".join(out)


def generate() -> dict[str, str]:
    """The generated files' text by file name."""
    m = _model()
    src = _source(m)
    body = _header("", len(m.consts)) + src
    digest = hashlib.sha256(body.encode()).hexdigest()
    guid = f"{{{digest[:8]}-{digest[8:12]}-{digest[12:16]}-{digest[16:20]}-{digest[20:32]}}}"
    return {HEADER_NAME: _header(guid, len(m.consts)), SOURCE_NAME: src}


def write(out_dir: Path = GENERATED_DIR) -> list[Path]:
    """Write the generated files into ``out_dir``; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in generate().items():
        path = out_dir / name
        path.write_text(text)
        paths.append(path)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m maggibot.symbolic.codegen_c", description=__doc__)
    ap.add_argument(
        "--out", type=Path, default=GENERATED_DIR, help="output folder (default: fmu_src/native/generated)"
    )
    args = ap.parse_args(argv)
    for path in write(args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
