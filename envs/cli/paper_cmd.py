"""``ins-testbed paper``: reproduce the paper's Table 1 and Fig. 3 from formulas (7)-(11)."""

from __future__ import annotations

import argparse

import numpy as np


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "paper",
        help="reproduce the paper's Table 1 and Fig. 3 (rhumb-line longitude)",
        description="Recompute Table 1 (longitude error (11) from azimuth and latitude errors) beside the "
        "paper's values, and plot Fig. 3 (error of the approximate rhumb formulas (8) and (9) against the "
        "exact (7)).  Writes table1.csv, fig3_taylor.png and fig3_mean.png.",
    )
    p.add_argument(
        "--out", default="out/paper", metavar="DIR", help="directory for the outputs (created; default: %(default)s)"
    )
    p.set_defaults(func=run)
    return p


def _table1_lines(rows) -> list[str]:
    head = f"{'dA':>6} {'dphi':>6} {'paper dlambda':>14} {'(11) dlambda':>13} {'diff':>8}"
    body = [f"{r.d_azimuth:6g} {r.d_lat:6g} {r.paper_d_lon:14.2f} {r.d_lon:13.4f} {r.diff:+8.4f}" for r in rows]
    return [head, *body]


def run(args) -> int:
    from ins_testbed.align import paper

    c = paper.PAPER_TABLE1_CASE
    rows = paper.table1()
    print(
        f"Table 1: lambda0 = {c['lon0_deg']:g} deg, phi0 = {c['lat0_deg']:g} deg, phi = {c['lat_deg']:g} deg, "
        f"A = {c['azimuth_deg']:g} deg; arc minutes, formula (11)"
    )
    print("\n".join(_table1_lines(rows)))
    print(f"max |diff| = {max(abs(r.diff) for r in rows):.4f} arcmin")
    s = paper.sphere_vs_ellipsoid()
    print(
        f"longitude difference of the Table-1 case: sphere (7) {s['sphere_deg']:.5f} deg, "
        f"WGS-84 ellipsoid {s['ellipsoid_deg']:.5f} deg ({s['diff_arcmin']:.3f} arcmin apart)"
    )
    for method in ("taylor", "mean"):
        worst = np.max(paper.fig3_curves(method=method), axis=1)
        per_lat = ", ".join(f"phi {lat:g} deg {v:.3f}" for lat, v in zip(paper.FIG3_LATS_DEG, worst))
        print(f"Fig. 3 {method}: max |error| over |A| <= 85 deg, arcmin: {per_lat}")
    for path in paper.write_paper_outputs(args.out):
        print(f"wrote {path}")
    return 0
