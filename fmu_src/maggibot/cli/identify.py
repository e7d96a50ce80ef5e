"""``maggibot identify FILE``: frame mass, centre of mass, yaw inertia and rolling resistance of a run."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from ..core.errors import UserError
from ..core.params import parse_assignment

if TYPE_CHECKING:
    from ..numerics import identify as idf


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "identify",
        help="identify m4, l2, Iz4, f1, f2 from a measured run (MCAP log of simulate, or CSV)",
        description="Fit the base parameters of Maggi's equations (M11, M12, M22, m4_l2, R1, R2) to "
        "measured torques and wheel rates, integrated over short windows; print them and the physical "
        "parameters with 95 % intervals.  CSV: header row with t, M1, M2, alpha1_dot, alpha2_dot "
        "[s, N.m, rad/s]; torques held from each sample to the next.",
    )
    p.add_argument("file", type=Path, help="MCAP log written by `maggibot simulate`, or a CSV file")
    p.add_argument(
        "--rolling",
        choices=("paper", "smooth"),
        default=None,
        help="rolling model (default: the log's; for a CSV the paper's)",
    )
    p.add_argument(
        "--rolling-eps", type=float, default=None, metavar="E", help="smooth model's rolling_eps [rad/s]"
    )
    p.add_argument(
        "--known",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a known parameter (SI units), overriding the log's and the paper's value; repeatable",
    )
    p.add_argument(
        "--window",
        type=float,
        default=None,
        metavar="S",
        help="length of the integration windows [s] (default: the library's DEFAULT_WINDOW, 0.5 s)",
    )
    p.add_argument("--json", type=Path, default=None, metavar="OUT", help="write the result as JSON")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG", help="measured vs predicted torques")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..numerics import identify as idf  # numpy/scipy only when the command runs

    meas = idf.read_measurement(args.file)
    overrides: dict[str, float | str] = dict(parse_assignment(a) for a in args.known)
    if args.rolling is not None:
        overrides["rolling_model"] = args.rolling
    if args.rolling_eps is not None:
        overrides["rolling_eps"] = args.rolling_eps
    known = idf.known_params(meas, overrides)
    window = idf.DEFAULT_WINDOW if args.window is None else args.window
    result = idf.identify(meas, known, window=window)
    print(result.format())
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(result.as_dict(), indent=2) + "\n")
        except OSError as exc:
            raise UserError(f"--json {args.json}: cannot write: {exc.strerror}") from None
        print(f"wrote {args.json}")
    if args.plot is not None:
        plot(result, args.plot)
        print(f"wrote {args.plot}")
    return 0


def plot(result: idf.Identification, path: Path) -> None:
    """Window-mean torques, measured and predicted by the identified model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, meas, pred = result.predicted_window_torques()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    for i, ax in enumerate(axes):
        ax.plot(t, meas[:, i], ".", ms=3, label="measured")
        ax.plot(t, pred[:, i], "-", lw=1, label="identified model")
        ax.set_ylabel(f"M{i + 1} [N.m] (window mean)")
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"identification: rms residual {result.rms_residual:.3g} N.m")
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise UserError(f"--plot {path}: cannot write: {exc.strerror}") from None
    finally:
        plt.close(fig)
