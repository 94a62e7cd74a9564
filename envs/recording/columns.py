"""The run's data as whole columns in a recording: the part of
:class:`ins_testbed.envs.recording.writer.RunRecorder` that writes the IMU output and the truth per sample
and the final result of ``ins-testbed align`` (the estimates are :mod:`.estimates`').

IMU rate in deg/h, or deg/s where the first data or the scenario's events bring rates past 1 deg/s
(``imu/rate_deg_h`` or ``imu/rate_deg_s``), specific force in m/s^2 (IMU frame x, y, z) and, for the
axis that carries gravity (z), its offset from 1 g in mg (``imu/specific_force_z_mg``); chassis pose as
``Transform3D`` in the ENU frame of :mod:`ins_testbed.models.frames` (m, quaternion x, y, z, w as Rerun
takes it); all on ``sim_time`` (s).  The units are chosen on the first data (:mod:`.units`) and kept in
the recorder's ``layout``.  :class:`ColumnsMixin` uses the recorder's ``_rec``, ``_series``,
``_flag_events``, ``_flag_states``, ``log_events``, ``include_increments``, ``_chassis_origin_n``,
``_scheduled``, ``layout``, ``_imu_units``, ``_energy_lohi`` and ``_last_t``.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from ins_testbed.envs.recording.documents import result_markdown
from ins_testbed.envs.recording.entities import (
    AXIS_COLORS,
    CHASSIS_ENTITY,
    ENERGY_FLOOR_J,
    FLAG_STATES,
    FORCE_ENTITY,
    RATE_ENTITY,
    RESULT_DOC,
    TIMELINE,
)
from ins_testbed.envs.recording.text import final_event_lines
from ins_testbed.envs.recording.units import DEG_S, near_g_sign, nice_range, offset_mg, rate_unit
from ins_testbed.envs.testbed.sim import ImuRecord
from ins_testbed.models import frames
from ins_testbed.models.units import DEG_PER_H

#: The rate in deg/s (where :func:`~.units.rate_unit` picks it) and the vertical force's offset from 1 g, mg.
RATE_DEG_S_ENTITY = "imu/rate_deg_s"
FORCE_Z_MG_ENTITY = "imu/specific_force_z_mg"


class ColumnsMixin:
    """IMU output, truth, estimates and the final result of a ``RunRecorder``, as whole columns."""

    def log_record(self, rec: ImuRecord) -> None:
        """IMU output and truth of a record as whole columns on ``sim_time`` (no buffering).

        Rates (deg/h or deg/s) and specific force (m/s^2), x, y, z in fixed colours, and the vertical
        force's offset from 1 g (mg) where z carries gravity (units chosen on the first record, see the
        module docstring); the chassis pose (``Transform3D`` columns: translation = rest origin +
        ``pos_n``, m; quaternion from ``q_nb`` through :func:`ins_testbed.models.frames.quat_wxyz_to_xyzw`);
        every numeric ``extras`` array as ``truth/<key>`` (the 0/1 flags also as state lanes,
        ``energy_j`` also as its log10); saturation starts and ends as events; with
        ``include_increments`` the increments (rad, m/s) and the saturation flag (0/1) per sample.
        """
        if len(rec) == 0:
            return
        t = np.asarray(rec.t, dtype=float)
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        send = self._rec.send_columns
        extra = []
        if self.include_increments:
            extra = [
                ("imu/dtheta_rad", rec.dtheta),
                ("imu/dvel_m_s", rec.dvel),
                ("imu/saturated", rec.saturated.astype(float)),
            ]
        self.log_imu(t, rec.rate, rec.specific_force, extra)
        self._flag_events("saturated", t, rec.saturated, "IMU saturated (an axis beyond its range)", "WARN")
        send(
            CHASSIS_ENTITY,
            idx,
            rr.Transform3D.columns(
                translation=rec.pos_n + self._chassis_origin_n, quaternion=frames.quat_wxyz_to_xyzw(rec.q_nb)
            ),
        )
        self._log_extras(rec, t, idx)
        self._last_t = max(self._last_t, float(t[-1]))

    def log_imu(self, t, rate_rad_s, force_m_s2, extra=()) -> None:
        """IMU output as whole columns at sim times ``t`` (s): the rate (rad/s in; deg/h or deg/s logged) and
        the specific force (m/s^2), IMU axes x, y, z in fixed colours, and the z force's offset from 1 g (mg)
        where z carries gravity, in the units chosen on the first call (see the module docstring); ``extra``:
        further (entity, values) columns at the same times."""
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        rate_rad_s, force_m_s2 = np.asarray(rate_rad_s, dtype=float), np.asarray(force_m_s2, dtype=float)
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        rate_entity, per, sign = self._choose_imu_units(rate_rad_s, force_m_s2)
        columns = [(rate_entity, rate_rad_s / DEG_PER_H / per), (FORCE_ENTITY, force_m_s2)]
        if sign:
            columns.append((FORCE_Z_MG_ENTITY, offset_mg(force_m_s2[:, 2], sign)))
        for entity, values in columns[::2]:  # the rate and the z offset: y ranges from every value written
            lo, hi = self._imu_lohi.get(entity, (math.inf, -math.inf))
            lo, hi = min(lo, float(np.nanmin(values))), max(hi, float(np.nanmax(values)))
            self._imu_lohi[entity] = (lo, hi)
            self.layout.ranges[entity] = nice_range(lo, hi, margin=0.05)
        for entity, values in [*columns, *extra]:
            if values.ndim == 2:
                self._series(entity, ["x", "y", "z"], AXIS_COLORS)
            elif entity == FORCE_Z_MG_ENTITY:
                self._series(entity, ["z - 1 g"], [AXIS_COLORS[2]])
            self._rec.send_columns(entity, idx, rr.Scalars.columns(scalars=values))

    def _choose_imu_units(self, rate_rad_s, force_m_s2) -> tuple[str, float, int]:
        """The rate's entity and size (deg/h per unit) and the sign of the g the z axis carries (0: none),
        chosen on the first data: deg/s if its peak rate passes 1 deg/s or a scenario event is still to
        come (a disturbance will), the z offset where its mean sits within 20 % of 1 g."""
        if self._imu_units is None:
            unit = DEG_S if self._scheduled else rate_unit(rate_rad_s / DEG_PER_H)
            entity = RATE_DEG_S_ENTITY if unit is DEG_S else RATE_ENTITY
            sign = near_g_sign(force_m_s2[:, 2])
            self._imu_units = (entity, unit.per, sign)
            self.layout.rate = (entity, unit.label)
            self.layout.force_z = FORCE_Z_MG_ENTITY if sign else None
        return self._imu_units

    def _log_extras(self, rec: ImuRecord, t, idx) -> None:
        """Every numeric ``extras`` array of a record as ``truth/<key>`` (see :meth:`log_record`)."""
        send = self._rec.send_columns
        for key, values in rec.extras.items():
            v = np.asarray(values)
            if v.dtype.kind in "biuf" and len(v) == len(rec):
                entity = f"truth/{key}"
                self._series(entity, None)
                send(entity, idx, rr.Scalars.columns(scalars=v.astype(float)))
                if key in FLAG_STATES:
                    self._flag_states(entity, t, v.astype(bool))
                if key == "energy_j":
                    self._series("truth/log10_energy_j", [f"log10 energy / J (floor {ENERGY_FLOOR_J:g} J)"])
                    log_e = np.log10(np.maximum(v.astype(float), ENERGY_FLOOR_J))
                    send("truth/log10_energy_j", idx, rr.Scalars.columns(scalars=log_e))
                    lo, hi = self._energy_lohi
                    self._energy_lohi = (min(lo, float(log_e.min())), max(hi, float(log_e.max())))
                    lo, hi = math.floor(self._energy_lohi[0]), math.ceil(self._energy_lohi[1])
                    self.layout.energy_range = (float(lo), float(max(hi, lo + 1)))

    def log_final(self, result: dict, t_s: float | None = None) -> None:
        """Final result of ``ins-testbed align`` (its ``--json`` object): static ``align/final`` values (the
        method that ran as ``method_ran``, ``method_asked``, ``method_reason``), the ``meta/result``
        document and the final errors as events (short lines, named by the method)."""
        values = {}
        for part in ("estimate", "truth", "error", "predicted_sigma"):  # keys carry their units (_deg, _arcsec)
            for key, v in result.get(part, {}).items():  # a withheld 1-sigma's KEY_note is text, kept as it is
                values[f"{part}_{key}"] = v if isinstance(v, str) else float(v)
        for key, v in result.get("window", {}).items():
            values[f"window_{key}"] = v
        method = result.get("method") or {}
        for key in ("ran", "asked", "reason"):
            if method.get(key) is not None:
                values[f"method_{key}"] = str(method[key])
        self._rec.log("align/final", rr.AnyValues(**values), static=True)
        doc = result_markdown(values)
        self._rec.log(RESULT_DOC, rr.TextDocument(doc, media_type=rr.MediaType.MARKDOWN), static=True)
        lines = final_event_lines(values.get("method_ran"), result.get("error", {}))
        self.log_events([self._last_t if t_s is None else t_s] * len(lines), lines)
