"""The default Rerun blueprint: the layout a reviewer sees first when a recording opens.

The 3D scene and the events on the left; on the right, tabs of plots: the stillness detectors (for
``ins-testbed detect``), the alignment errors with their 1-sigma band, the estimates against the
truth, the IMU stream with its truth, and the scenario.
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from ins_testbed.align.window import WINDOW_QUANTITIES

from .entities import EVENTS_ENTITY


def default_blueprint(detectors: Sequence[str] = (), alignment: bool = True) -> rrb.Blueprint:
    """The layout a reviewer sees first: the 3D scene and events left; IMU and alignment plots right.

    Parameters
    ----------
    detectors : sequence of str
        Stillness detectors whose ``detect/<name>/...`` statistics the recording holds (``ins-testbed
        detect``): adds a first tab with one plot per detector (log10 of the statistic and of its
        threshold) and one of the stillness truth beside each detector's decisions.
    alignment : bool
        Include the alignment tabs (errors with their 1-sigma band, estimates against the truth).
    """
    tabs = [*_detector_tabs(detectors), *(_alignment_tabs() if alignment else []), _imu_tab()]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(_scene_view(), rrb.TextLogView(origin=EVENTS_ENTITY, name="events"), row_shares=[3, 1]),
            rrb.Tabs(*tabs, rrb.TextDocumentView(origin="meta", name="scenario"), active_tab=0),
            column_shares=[1, 1],
        ),
        collapse_panels=False,
    )


def _scene_view() -> rrb.Spatial3DView:
    """The 3D scene in the site's ENU frame, seen from 7 m east, 9 m south and 5 m up, looking at the car."""
    return rrb.Spatial3DView(
        origin="world",
        name="scene (ENU)",
        eye_controls=rrb.EyeControls3D(position=[7.0, -9.0, 5.0], look_target=[0.0, 0.0, 0.6], eye_up=[0.0, 0.0, 1.0]),
    )


def _alignment_tabs() -> list[rrb.Vertical]:
    """The growing-window tabs: the errors with their 1-sigma band, then the estimates against the truth."""
    errors = rrb.Vertical(
        *[
            rrb.TimeSeriesView(origin=f"align/{q}/error_arcsec", name=f"{q} error, arcsec (+-1 sigma)")
            for q in WINDOW_QUANTITIES
        ],
        name="alignment errors",
    )
    values = rrb.Vertical(
        *[
            rrb.TimeSeriesView(origin=f"align/{q}/value_deg", name=f"{q}, deg (estimate, truth)")
            for q in WINDOW_QUANTITIES
        ],
        name="estimates vs truth",
    )
    return [errors, values]


def _imu_tab() -> rrb.Vertical:
    """The IMU stream, the disturbance energy and the 0/1 flags (stillness truth, disturbed, accepted)."""
    return rrb.Vertical(
        rrb.TimeSeriesView(origin="imu/rate_rad_s", name="angular rate, rad/s"),
        rrb.TimeSeriesView(origin="imu/specific_force_m_s2", name="specific force, m/s^2"),
        rrb.TimeSeriesView(origin="truth/energy_j", name="truth: disturbance kinetic energy, J"),
        rrb.TimeSeriesView(
            origin="/",
            contents=["truth/still", "truth/disturbed", "align/window/accepted"],
            name="still (truth), disturbed (truth), accepted (detector): 0/1",
        ),
        name="IMU",
    )


def _detector_tabs(detectors: Sequence[str]) -> list[rrb.Vertical]:
    """The stillness-detector tab (none without detectors): each statistic against its threshold on a
    log10 scale, then the truth beside every detector's decisions."""
    if not detectors:
        return []
    plots = [
        rrb.TimeSeriesView(origin=f"detect/{n}/log10", name=f"{n.upper()}: log10 statistic, log10 threshold")
        for n in detectors
    ]
    decisions = rrb.TimeSeriesView(
        origin="/",
        contents=["truth/still", *[f"detect/{n}/still" for n in detectors]],
        name="still: truth and each detector's decision, 0/1",
    )
    return [rrb.Vertical(*plots, decisions, name="stillness detectors")]
