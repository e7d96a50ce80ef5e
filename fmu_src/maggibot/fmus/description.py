"""modelDescription.xml of the FMUs, generated from the variable table :mod:`maggibot.core.variables`.

pythonfmu writes no units, UnitDefinitions or InitialUnknowns; this writes the whole file,
so the Python FMU and the native FMU describe the same variables the same way.
"""

from __future__ import annotations

import datetime
import functools
import random
import xml.etree.ElementTree as ET
from collections.abc import Mapping

from .. import __version__
from ..core.model import STATE_NAMES, Dynamics
from ..core.params import REAL_NAMES, Params
from ..core.variables import DEFAULT_STEP, DEFAULT_STOP_TIME, ROLLING_CODES, UNIT_DEFINITIONS, VARIABLES

MODEL_NAME = "MaggiRobot"
DESCRIPTION = (
    "Two-wheeled mobile robot of Giergiel & Zylski (Maggi's equations): wheel torques M1, M2 in; "
    "pose, wheel rates, contact forces and kinetic energy out"
)


@functools.cache
def step_dependencies() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """Which states and inputs each output and each derivative depends on (after initialization).

    Found by perturbing :class:`maggibot.core.model.Dynamics` at random asymmetric points with the
    smooth rolling model (a superset of the paper model's dependencies).
    """
    rng = random.Random(5)
    knowns = [*STATE_NAMES, "M1", "M2"]
    out_deps: dict[str, set[str]] = {}
    der_deps: dict[str, set[str]] = {s: set() for s in STATE_NAMES}
    for _ in range(3):
        p = Params(
            m1=rng.uniform(1, 2),
            m2=rng.uniform(1, 2),
            m4=rng.uniform(4, 6),
            l2=rng.uniform(0.03, 0.1),
            Iz1=rng.uniform(0.005, 0.01),
            Iz2=rng.uniform(0.005, 0.01),
            rolling_model="smooth",
        )
        dyn = Dynamics(p)
        base = [rng.uniform(-2, 2) for _ in range(7)] + [rng.uniform(-1, 1), rng.uniform(-1, 1)]

        def evaluate(v: list[float], dyn: Dynamics = dyn) -> tuple[list[float], dict[str, float]]:
            x, M1, M2 = v[:7], v[7], v[8]
            outs = dict(zip(STATE_NAMES, x, strict=True))
            outs.update(dyn.outputs(x, M1, M2))
            return dyn.rhs(x, M1, M2), outs

        f0, y0 = evaluate(base)
        for j, name in enumerate(knowns):
            v = list(base)
            v[j] += 1e-3 * (1.0 + abs(v[j]))
            f1, y1 = evaluate(v)
            for s, a, b in zip(STATE_NAMES, f0, f1, strict=True):
                if abs(a - b) > 1e-12 * (1 + abs(a)):
                    der_deps[s].add(name)
            for k in y0:
                if abs(y0[k] - y1[k]) > 1e-12 * (1 + abs(y0[k])):
                    out_deps.setdefault(k, set()).add(name)
    return out_deps, der_deps


@functools.cache
def initial_dependencies() -> dict[str, frozenset[str]]:
    """The knowns each output (and each state derivative ``der(x)``) depends on at initialization.

    The knowns of Initialization Mode are the inputs M1, M2 and the parameters (all
    ``initial="exact"``): a state output ``xA`` is its parameter ``xA_0``; a derived output depends
    on the parameters, initial states and torques it reads. Found by perturbing
    :class:`maggibot.core.model.Dynamics` at random asymmetric points (smooth rolling model at
    non-zero wheel rates, so every rolling parameter shows), plus switching ``rolling_model``.
    """
    rng = random.Random(11)
    deps: dict[str, set[str]] = {s: {f"{s}_0"} for s in STATE_NAMES}
    x0_names = [f"{s}_0" for s in STATE_NAMES]
    for _ in range(3):
        base = Params(
            m1=rng.uniform(1, 2), m2=rng.uniform(1, 2), m4=rng.uniform(4, 6), l2=rng.uniform(0.03, 0.1),
            Iz1=rng.uniform(0.005, 0.01), Iz2=rng.uniform(0.005, 0.01), f1=rng.uniform(0.005, 0.02),
            rolling_model="smooth", rolling_eps=rng.uniform(0.5, 2.0),
        )  # fmt: skip
        x = [rng.uniform(-2, 2) for _ in range(5)] + [rng.uniform(-1, 1), rng.uniform(-1, 1)]
        u = [rng.uniform(-1, 1), rng.uniform(-1, 1)]

        def values(p: Params, x: list[float], u: list[float]) -> dict[str, float]:
            dyn = Dynamics(p)
            out = dyn.outputs(x, u[0], u[1])
            out.update({f"der({s})": d for s, d in zip(STATE_NAMES, dyn.rhs(x, u[0], u[1]), strict=True)})
            return out

        y0 = values(base, x, u)
        cases: list[tuple[str, dict[str, float]]] = []
        for name in REAL_NAMES:
            v = float(getattr(base, name))
            cases.append((name, values(base.replace(**{name: v + 1e-3 * (1.0 + abs(v))}), x, u)))
        cases.append(("rolling_model", values(base.replace(rolling_model="paper"), x, u)))
        for j, name in enumerate(x0_names):
            xp = list(x)
            xp[j] += 1e-3 * (1.0 + abs(xp[j]))
            cases.append((name, values(base, xp, u)))
        for j, name in enumerate(("M1", "M2")):
            up = list(u)
            up[j] += 1e-3
            cases.append((name, values(base, x, up)))
        for known, y1 in cases:
            for k, a in y0.items():
                if abs(a - y1[k]) > 1e-12 * (1 + abs(a)):
                    deps.setdefault(k, set()).add(known)
    assert set(ROLLING_CODES) == {"paper", "smooth"}
    return {k: frozenset(v) for k, v in deps.items()}


def dependency_text(names: frozenset[str] | set[str], index: Mapping[str, int]) -> str:
    """The ``dependencies`` attribute: sorted 1-based indices, ``""`` for none."""
    return " ".join(str(i) for i in sorted(index[n] for n in names))


def _fmt(value: float | int) -> str:
    return str(value) if isinstance(value, int) else repr(float(value))


#: The log categories of our pythonfmu FMUs (pythonfmu's logger statuses).
LOG_CATEGORIES = (
    ("logStatusWarning", "messages with status fmi2Warning"),
    ("logStatusDiscard", "messages with status fmi2Discard"),
    ("logStatusError", "messages with status fmi2Error"),
    ("logStatusFatal", "messages with status fmi2Fatal"),
    ("logAll", "all messages"),
)


def add_unit_definitions(
    root: ET.Element, used: set[str], definitions: Mapping[str, Mapping[str, int]] = UNIT_DEFINITIONS
) -> None:
    """``<UnitDefinitions>`` of the units ``used`` (SI base-unit exponents from ``definitions``)."""
    missing = used - set(definitions)
    if missing:
        raise ValueError(f"units without a definition: {', '.join(sorted(missing))}")
    units = ET.SubElement(root, "UnitDefinitions")
    for name in sorted(used):
        unit = ET.SubElement(units, "Unit", {"name": name})
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in definitions[name].items()})


def add_log_categories(root: ET.Element) -> None:
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", {"name": name, "description": text})


def model_description(
    guid: str,
    *,
    co_simulation: Mapping[str, str] | None = None,
    model_exchange: Mapping[str, str] | None = None,
    generation_tool: str = f"maggibot {__version__} (pythonfmu)",
) -> bytes:
    """The modelDescription.xml bytes (UTF-8) for ``guid``.

    ``co_simulation`` / ``model_exchange``: attributes of the CoSimulation / ModelExchange
    elements (at least ``modelIdentifier``); at least one must be given.
    """
    if co_simulation is None and model_exchange is None:
        raise ValueError("an FMU needs a CoSimulation or a ModelExchange interface")
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": MODEL_NAME,
            "guid": guid,
            "description": DESCRIPTION,
            "author": "maggibot",
            "version": __version__,
            "license": "MIT",
            "generationTool": generation_tool,
            "generationDateAndTime": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    if model_exchange is not None:
        ET.SubElement(root, "ModelExchange", dict(model_exchange))
    if co_simulation is not None:
        ET.SubElement(root, "CoSimulation", dict(co_simulation))
    add_unit_definitions(root, {v.unit for v in VARIABLES if v.unit})
    add_log_categories(root)
    ET.SubElement(
        root,
        "DefaultExperiment",
        {"startTime": "0.0", "stopTime": _fmt(DEFAULT_STOP_TIME), "stepSize": _fmt(DEFAULT_STEP)},
    )
    mvs = ET.SubElement(root, "ModelVariables")
    for v in VARIABLES:
        attrs = {
            "name": v.name,
            "valueReference": str(v.vr),
            "description": v.description,
            "causality": v.causality,
        }
        if v.causality == "parameter":
            attrs.update(variability="fixed", initial="exact")
        else:
            attrs["variability"] = "discrete" if v.type == "Integer" else "continuous"
        sv = ET.SubElement(mvs, "ScalarVariable", attrs)
        type_attrs: dict[str, str] = {}
        if v.type == "Real":
            if not v.unit:
                raise ValueError(f"Real variable {v.name} has no unit")
            type_attrs["unit"] = v.unit
        if v.name == "rolling_model":
            type_attrs.update(min="0", max="1")
        if v.start is not None:
            type_attrs["start"] = _fmt(v.start)
        ET.SubElement(sv, v.type, type_attrs)
    index = {v.name: k + 1 for k, v in enumerate(VARIABLES)}  # 1-based, as FMI counts
    # CS outputs depend on the inputs they feed through from (the state is internal to the FMU)
    inputs = {v.name for v in VARIABLES if v.causality == "input"}
    feeds = {k: d & inputs for k, d in step_dependencies()[0].items()}
    structure = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(structure, "Outputs")
    init = ET.SubElement(structure, "InitialUnknowns")
    for v in VARIABLES:
        if v.causality == "output":
            deps = " ".join(str(index[m]) for m in sorted(feeds.get(v.name, ()), key=index.__getitem__))
            ET.SubElement(outs, "Unknown", {"index": str(index[v.name]), "dependencies": deps})
            ET.SubElement(
                init,
                "Unknown",
                {
                    "index": str(index[v.name]),
                    "dependencies": dependency_text(initial_dependencies()[v.name], index),
                },
            )
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
