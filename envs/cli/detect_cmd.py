"""``ins-testbed detect``: run a disturbance scenario and score the stillness detectors."""

from __future__ import annotations

import json
from pathlib import Path

from ._args import finite_float, nonneg_float, positive_float, seed


def add_parser(sub) -> None:
    p = sub.add_parser(
        "detect",
        help="run a disturbance scenario and score the stillness detectors against the truth",
        description="Simulate the parked vehicle under a disturbance scenario and report, for each "
        "stillness detector (SHOE, MV, MAG, ARE), precision, recall and the latency to declare "
        "stillness after a disturbance ends; plot the detector statistics over the truth labels.",
    )
    p.add_argument("--scenario", default="busy", help="preset or scenario TOML file (default busy)")
    p.add_argument("--imu", default="tactical-fog", help="IMU preset, TOML file or ideal (default tactical-fog)")
    p.add_argument("--duration", type=positive_float, default=60.0, help="scored time, s (default 60)")
    p.add_argument("--settle", type=nonneg_float, default=10.0, help="settling time before it, s (default 10)")
    p.add_argument("--lat", type=finite_float, default=50.0, help="latitude, deg (default 50)")
    p.add_argument("--azimuth", type=finite_float, default=37.0, help="vehicle azimuth, deg (default 37)")
    p.add_argument("--window-s", type=positive_float, default=None, help="detector window, s (default 0.5)")
    p.add_argument(
        "--false-alarm",
        type=positive_float,
        default=None,
        help="per-window probability of declaring a still window moving, sets the thresholds (default 1e-3)",
    )
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    p.add_argument("--out", default="out/detect", help="folder for detect.png and detect.csv (default out/detect)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument(
        "--rrd",
        default=None,
        metavar="PATH",
        help="write a Rerun recording of the run (scene, IMU, truth, detector statistics, thresholds and "
        "decisions, the scenario's events); review it with `ins-testbed review PATH`",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from ins_testbed.models.scene import Site

    from ..detect import plot_detectors, score_detectors, summary_rows, write_csv
    from ..experiment import DETECT_WINDOW_S, FALSE_ALARM_P, Experiment, Simulation
    from ..progress import progress_bar

    window_s = args.window_s or DETECT_WINDOW_S
    p = args.false_alarm or FALSE_ALARM_P
    if not 0 < p < 1:
        raise ValueError(f"--false-alarm {p!r} must be in (0, 1)")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a folder")
    exp = Experiment(
        site=Site(args.lat, 0.0, args.azimuth),
        imu=args.imu,
        duration=args.duration,
        settle=args.settle,
        seed=args.seed,
        scenario=args.scenario,
    )
    sim = Simulation.of(exp)
    sc = sim.scenario
    with progress_bar(exp.settle + exp.duration, "simulating", disable=args.json) as bar:
        if args.rrd:
            rec, scores = _record(args, sim, window_s, p, bar)
        else:
            rec = sim.run(progress=bar)
            scores = score_detectors(rec, sim.vehicle.imu_spec, window_s, p)
    rows = summary_rows(scores)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "detect.csv")
    plot_detectors(
        rec,
        scores,
        sc.events(),
        out / "detect.png",
        f"scenario {sc.name}, IMU {args.imu}: stillness detectors against the truth",
    )
    still_frac = float(rec.extras["still"].mean())
    files = [str(out / "detect.csv"), str(out / "detect.png")] + ([str(args.rrd)] if args.rrd else [])
    if args.json:
        print(
            json.dumps(
                {
                    "scenario": sc.name,
                    "imu": args.imu,
                    "duration_s": args.duration,
                    "truth_still_fraction": still_frac,
                    "detectors": rows,
                    "files": files,
                },
                indent=2,
            )
        )
        return 0
    print(f"scenario {sc.name} ({sc.description or 'no description'})")
    print(
        f"IMU {args.imu}; {args.duration:g} s scored after {args.settle:g} s settling; truly still "
        f"{100 * still_frac:.1f} % of samples; window {window_s:g} s, false-alarm p {p:g}"
    )
    print(
        f"{'detector':9s} {'threshold':>10s} {'precision':>10s} {'recall':>8s} {'f1':>7s} "
        f"{'latency mean [s]':>17s} {'max [s]':>8s} {'missed':>7s}"
    )
    for r in rows:

        def f(v, fmt):
            return format(v, fmt) if v is not None else "n/a"

        print(
            f"{r['detector']:9s} {f(r['threshold'], '10.3g')} {f(r['precision'], '10.3f')} {f(r['recall'], '8.3f')} "
            f"{f(r['f1'], '7.3f')} {f(r['latency_mean_s'], '17.2f')} {f(r['latency_max_s'], '8.2f')} "
            f"{r['n_missed']:>4d}/{r['n_transitions']}"
        )
    print("\n".join(f"wrote {f}" for f in files))
    return 0


def _record(args, sim, window_s: float, p: float, progress):
    """Run the simulation, writing every chunk to ``args.rrd`` as it streams, then score the detectors
    and add their statistics: the record and the scores."""
    from dataclasses import asdict

    from ins_testbed.align import DETECTORS

    from ..detect import score_detectors
    from ..recording import RunRecorder, default_blueprint

    sc, tb = sim.scenario, sim.vehicle
    events = sc.events()
    describe = {
        "command": "detect",
        "scenario": sc.name,
        "description": sc.description,
        "site": asdict(tb.scene.site),
        "imu": args.imu,
        "duration": args.duration,
        "settle": args.settle,
        "seed": args.seed,
        "window_s": window_s,
        "false_alarm_p": p,
        # JSON has no infinity: an event lasting to the end of the run has no end time.
        "events": [[a, b if b is not None and b != float("inf") else None, text] for a, b, text in events],
    }
    with RunRecorder(args.rrd, blueprint=default_blueprint(detectors=DETECTORS, alignment=False)) as recorder:
        recorder.log_static(describe, args.imu)
        recorder.log_scene_geometry(tb.model)
        recorder.schedule_events(events)
        rec = sim.run(progress, on_chunk=recorder.log_chunk)  # the run detect makes without --rrd
        t0 = float(rec.t[0] - rec.dt_out)
        recorder.log_events([t0], [f"scored interval starts (settling ends) at {t0:.3f} s"])
        scores = score_detectors(rec, tb.imu_spec, window_s, p)
        recorder.log_detectors(rec.t, scores)
    return rec, scores
