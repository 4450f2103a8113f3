"""CLI: ``python -m parl.viz field --out fig.png [--action a0 a1 ...]``.

With ``--action`` (normalized, 5N+4 values; 14 for the paper's N = 2) the parameters are decoded
by the default ``APFDecoder``; without it a representative hand-set field is drawn.
"""

from __future__ import annotations

import argparse
import sys

from parl.control.apf import DEFAULT_EPS, DEFAULT_LENGTH_SCALE, APFDecoder
from parl.viz.field import plot_apf_field, representative_params


def _field(args: argparse.Namespace) -> int:
    if args.action is None:
        params = representative_params()
    else:
        n_extra = len(args.action) - 4
        if n_extra < 0 or n_extra % 5:
            print(f"error: --action has {len(args.action)} values; allowed: 5N+4 (14 for N=2)",
                  file=sys.stderr)
            return 2
        try:
            params = APFDecoder(num_gaussians=n_extra // 5).decode(args.action)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    out = plot_apf_field(
        params,
        length_scale=args.length_scale,
        eps=args.eps,
        out_png=args.out,
        z_slice=None if args.z_mm is None else args.z_mm * 1e-3,
        y_slice=args.y_mm * 1e-3,
        grid=args.grid,
    )
    print(out)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m parl.viz", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("field", help="plot the APF vector field on XY and XZ slices")
    p.add_argument("--out", default="apf_field.png", help="PNG path to write")
    p.add_argument("--action", type=float, nargs="+", default=None,
                   help="normalized action in [-1, 1] (5N+4 values); default: hand-set example")
    p.add_argument("--length-scale", type=float, default=DEFAULT_LENGTH_SCALE,
                   help="normalization length in metres (default %(default)s)")
    p.add_argument("--eps", type=float, default=DEFAULT_EPS, help="field eps, normalized units")
    p.add_argument("--z-mm", type=float, default=None,
                   help="goal-relative height of the XY slice in mm (default 5)")
    p.add_argument("--y-mm", type=float, default=0.0, help="goal-relative y of the XZ slice in mm")
    p.add_argument("--grid", type=int, default=23, help="arrows per axis")
    args = parser.parse_args(argv)
    if args.cmd == "field":
        return _field(args)
    parser.error(f"unknown command {args.cmd}")
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
