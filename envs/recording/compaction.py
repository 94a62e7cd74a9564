"""Compaction of a closed recording: :func:`compact_rrd` rewrites a ``.rrd`` file through Rerun's chunk optimiser
(the same rows, on the same ``sim_time`` timeline, in fewer and larger chunks), in bounded memory.

:class:`ins_testbed.envs.recording.writer.RunRecorder` calls it on a normal close where ``compact`` asks for it
(not by default: its 60 s columns are already chunks of the optimiser's size).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

#: Bytes sent to the new file between waits for the writer to catch up (its queue stays below this).
FLUSH_BYTES = 4 * 2**20
#: Largest merged chunk, bytes: the ``OBJECT_STORE`` profile's 2 MB made 512 kB, since each entity's group of
#: that size is held while the file is read (with the reader's and optimiser's copies, compaction of a
#: 600 s recording took 75 MB at 2 MB and 34 MB at 512 kB), 4 times the 20 s chunks the recorder wrote then
#: and about the size of its 60 s columns now (0.4 to 0.7 MB).
GROUP_BYTES = 512 * 2**10


def compact_rrd(path, blueprint: rrb.Blueprint | None = None, profile=None) -> None:
    """Rewrite a closed recording through Rerun's chunk optimiser: the same rows in fewer, larger chunks.

    The file is read chunk by chunk (Rerun's lazy chunk stream) and each entity's temporal chunks are
    gathered, in file order, until they would pass the size of one optimised chunk (the profile's
    ``max_rows`` rows or ``max_bytes`` bytes); each such group is then merged by the optimiser
    (``LazyChunkStream.collect(optimize=...)``) and written, static chunks as they come.  So at most one
    group per entity is in memory (:data:`GROUP_BYTES` each), whatever the recording's length, where
    collecting the whole store at once held all of it.

    The application and recording ids stay; ``blueprint`` is written as the default blueprint (Rerun's
    reader gives a file's recording store, not its blueprint).  ``profile``: the optimiser's
    ``rerun.chunk.OptimizationProfile`` (None: ``OBJECT_STORE`` with ``max_bytes`` :data:`GROUP_BYTES`), whose
    ``max_rows`` and ``max_bytes`` also size the groups.  Atomic: a new file, then renamed over ``path``.
    """
    from rerun.chunk import OptimizationProfile, RrdReader

    path = Path(path)
    reader = RrdReader(path)
    (entry,) = reader.recordings()
    if profile is None:
        profile = dataclasses.replace(OptimizationProfile.OBJECT_STORE, max_bytes=GROUP_BYTES)
    tmp = path.with_name(path.name + ".compacting")
    out = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id, send_properties=False)
    try:
        try:
            out.save(str(tmp), default_blueprint=blueprint)
            _send_compacted(out, reader.stream(store=entry), profile)
            out.flush()
        finally:
            out.disconnect()
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _send_compacted(out: rr.RecordingStream, chunks, profile) -> None:
    """Send ``chunks`` (in file order) to ``out``, each entity's temporal ones merged in groups of at most
    one optimised chunk's rows and bytes (see :func:`compact_rrd`)."""
    from rerun.chunk import LazyChunkStream

    groups: dict[str, tuple[list, int, int]] = {}  # entity -> (chunks, rows, bytes) gathered

    queued = [0]  # bytes sent since the stream was last flushed

    def send(entity: str) -> None:
        group = groups.pop(entity, None)
        if group is not None:
            out.send_chunks(LazyChunkStream.from_iter(group[0]).collect(optimize=profile))
            queued[0] += group[2]
            if queued[0] >= FLUSH_BYTES:  # the file sink queues what it has not written: bound it
                out.flush()
                queued[0] = 0

    for chunk in chunks:
        if chunk.is_static or chunk.is_empty:
            out.send_chunks([chunk])
            continue
        entity, rows, size = chunk.entity_path, chunk.num_rows, chunk.to_record_batch().nbytes
        kept, n, b = groups.get(entity, ([], 0, 0))
        if kept and (n + rows > profile.max_rows or b + size > profile.max_bytes):
            send(entity)
            kept, n, b = [], 0, 0
        groups[entity] = ([*kept, chunk], n + rows, b + size)
    for entity in list(groups):
        send(entity)
