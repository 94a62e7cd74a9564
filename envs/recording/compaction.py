"""Compaction of a closed recording: :func:`compact_rrd` rewrites a ``.rrd`` file through Rerun's chunk
optimiser (the same rows, on the same ``sim_time`` timeline, in fewer and larger chunks).

:class:`ins_testbed.envs.recording.writer.RunRecorder` calls it on a normal close.
"""

from __future__ import annotations

import os
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb


def compact_rrd(path, blueprint: rrb.Blueprint | None = None) -> None:
    """Rewrite a closed recording through Rerun's chunk optimiser: the same rows in fewer, larger chunks.

    The application and recording ids stay; ``blueprint`` is written as the default blueprint (Rerun's
    reader gives a file's recording store, not its blueprint).  Atomic: a new file, then renamed over
    ``path``.
    """
    from rerun.chunk import OptimizationProfile, RrdReader

    path = Path(path)
    reader = RrdReader(path)
    (entry,) = reader.recordings()
    store = reader.stream().collect(optimize=OptimizationProfile.OBJECT_STORE)
    tmp = path.with_name(path.name + ".compacting")
    out = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id, send_properties=False)
    try:
        try:
            out.save(str(tmp), default_blueprint=blueprint)
            out.send_chunks(store)
            out.flush()
        finally:
            out.disconnect()
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
