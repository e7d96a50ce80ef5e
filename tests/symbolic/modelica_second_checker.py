"""Flatten and simulate Modelica models with the PyPI ``modelica`` toolchain; print JSON.

Run by ``test_modelica.py`` in its own Python >= 3.12 venv (the toolchain needs 3.12):

    python modelica_second_checker.py PACKAGE_DIR STUB_PACKAGE_MO TOL MODEL:STOP:DT:VAR,VAR ...

The toolchain discards ``within`` clauses and does not read package directories, so the
directory package is assembled into one source text (``package.order`` gives the order).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from modelica.lang import parse
from modelica.sim import causalize, flatten, simulate

_WITHIN = re.compile(r"^(\s*//[^\n]*\n)*\s*within[^;]*;\s*")


def assemble(d: Path) -> str:
    """One source text for the directory package ``d``: its package.mo with every child inlined."""
    text = _WITHIN.sub("", (d / "package.mo").read_text(encoding="utf-8"))
    parts = []
    for name in (d / "package.order").read_text(encoding="utf-8").split():
        child = d / name
        parts.append(assemble(child) if child.is_dir() else _WITHIN.sub("", (d / f"{name}.mo").read_text()))
    end = text.rstrip().rfind(f"end {d.name};")
    return text[:end] + "\n".join(parts) + "\n" + text[end:]


def main(argv: list[str]) -> dict[str, object]:
    package, stub, tol = Path(argv[0]), Path(argv[1]), float(argv[2])
    asts = [parse(assemble(package)), parse(_WITHIN.sub("", stub.read_text(encoding="utf-8")))]
    out: dict[str, object] = {}
    for spec in argv[3:]:
        model, stop, dt, names = spec.split(":")
        n = round(float(stop) / float(dt))
        times = [k * float(dt) for k in range(n + 1)]
        system = causalize(flatten(asts, model))
        res = simulate(system, stop=float(stop), tolerance=tol, times=times)
        t = list(res.time)
        idx = [min(range(len(t)), key=lambda i, x=x: abs(t[i] - x)) for x in times]
        out[model] = {
            "states": list(system.states),
            "time": [t[i] for i in idx],
            **{v: [float(res[v][i]) for i in idx] for v in names.split(",")},
        }
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:])))
