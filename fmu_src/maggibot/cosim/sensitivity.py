"""Global sensitivity of the sweep figures: Sobol indices with SALib (optional extra ``sensitivity``).

The design is Saltelli's (``SALib.sample.sobol``, first-order and total indices only): ``runs``
base samples N (a power of 2) give N (D + 2) runs for D varied keys, each key over its range
(``uniform``: [low, high]; ``normal``: mean, std).  The runs go through the ordinary sweep
(:mod:`maggibot.cosim.sweep`, any solver, serial or dask); :func:`indices` then gives, for every
figure and key, the first-order index S1 (the share of the figure's variance the key explains
alone) and the total index ST (its share including all interactions), with SALib's bootstrap
confidence half-widths.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .sweep import FIGURES, Spec, SweepError


def _salib() -> Any:
    try:
        import SALib  # noqa: F401
    except ImportError:
        raise SweepError("SALib is not installed: pip install 'maggibot[sensitivity]'") from None
    from SALib.analyze import sobol as analyze
    from SALib.sample import sobol as sample

    return sample, analyze


def problem(spec: Spec) -> dict[str, Any]:
    """The SALib problem of ``spec``'s varied keys (sorted), checked."""
    keys = sorted(spec.vary)
    if not keys:
        raise SweepError("--sensitivity needs at least one [vary] key")
    bounds, dists = [], []
    for k in keys:
        d = spec.vary[k]
        if d.get("dist") == "uniform":
            if not d["high"] > d["low"]:
                raise SweepError(f"vary.{k}: --sensitivity needs high > low")
            bounds.append([float(d["low"]), float(d["high"])])
            dists.append("unif")
        elif d.get("dist") == "normal":
            if not d["std"] > 0:
                raise SweepError(f"vary.{k}: --sensitivity needs std > 0")
            bounds.append([float(d["mean"]), float(d["std"])])
            dists.append("norm")
        else:
            raise SweepError(
                f"vary.{k}: --sensitivity needs dist = 'uniform' or 'normal' (not values = [...])"
            )
    return {"num_vars": len(keys), "names": keys, "bounds": bounds, "dists": dists}


def design(spec: Spec) -> tuple[list[str], np.ndarray]:
    """Saltelli's design for ``spec``: (keys, values of shape (N (D + 2), D)), N = ``runs``."""
    n = spec.n_runs
    if n < 2 or n & (n - 1):
        raise SweepError(f"runs={n}: --sensitivity needs a power of 2 (base samples; N (D + 2) runs in all)")
    sample, _ = _salib()
    prob = problem(spec)
    values = sample.sample(prob, n, calc_second_order=False, seed=spec.seed)
    return prob["names"], np.asarray(values, dtype=float)


def indices(spec: Spec, figures: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """S1 and ST (with confidence half-widths) of every figure w.r.t. every key, from the
    figures of the runs of :func:`design` in run order.  A figure with no variance gets NaN."""
    _, analyze = _salib()
    prob = problem(spec)
    rows = []
    for name in FIGURES:
        y = np.asarray(figures[name], dtype=float)
        if not np.all(np.isfinite(y)):
            raise SweepError(f"{name}: some runs failed; the indices need every run")
        if float(np.var(y)) <= 1e-30 * max(1.0, float(np.mean(y * y))):
            res: Any = {k: [math.nan] * len(prob["names"]) for k in ("S1", "S1_conf", "ST", "ST_conf")}
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = analyze.analyze(prob, y, calc_second_order=False, seed=spec.seed)
        for j, key in enumerate(prob["names"]):
            rows.append(
                {
                    "figure": name,
                    "parameter": key,
                    "S1": float(res["S1"][j]),
                    "S1_conf": float(res["S1_conf"][j]),
                    "ST": float(res["ST"][j]),
                    "ST_conf": float(res["ST_conf"][j]),
                }
            )
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    """The indices as a text table, keys by decreasing ST within each figure."""
    lines = [f"{'figure':<9} {'parameter':<16} {'S1':>8} {'+-':>6} {'ST':>8} {'+-':>6}"]
    for name in FIGURES:
        sel = sorted((r for r in rows if r["figure"] == name), key=lambda r: -np.nan_to_num(r["ST"]))
        for r in sel:
            lines.append(
                f"{r['figure']:<9} {r['parameter']:<16} {r['S1']:8.3f} {r['S1_conf']:6.3f} "
                f"{r['ST']:8.3f} {r['ST_conf']:6.3f}"
            )
    return "\n".join(lines)


def write_csv(path: Path, rows: list[dict[str, Any]]) -> Path:
    """The indices to CSV (written beside and renamed: no half file under the name)."""
    import csv
    import os

    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)
    return path


def write_plot(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Bar chart: one panel per figure, S1 and ST per key (error bars: confidence)."""
    import os

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted({r["parameter"] for r in rows})
    names = list(FIGURES)
    cols = 4
    nrow = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(nrow, cols, figsize=(3.2 * cols, 2.8 * nrow), squeeze=False, sharey=True)
    x = np.arange(len(keys))
    for ax, name in zip(axes.flat, names, strict=False):
        by = {r["parameter"]: r for r in rows if r["figure"] == name}
        s1 = [by[k]["S1"] for k in keys]
        st = [by[k]["ST"] for k in keys]
        ax.bar(x - 0.2, s1, 0.4, yerr=[by[k]["S1_conf"] for k in keys], label="S1 (first order)")
        ax.bar(x + 0.2, st, 0.4, yerr=[by[k]["ST_conf"] for k in keys], label="ST (total)")
        ax.set_title(f"{name} [{FIGURES[name]}]", fontsize=9)
        ax.set_xticks(x, keys, rotation=60, fontsize=7)
        ax.set_ylim(0, 1.1)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Sobol indices of the sweep figures")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path
