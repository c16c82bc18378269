"""Salvage of a recording whose writer was killed: every complete record, rewritten as a finished MCAP file."""
from __future__ import annotations

import os
import struct

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from walkover._version import __version__
from walkover.common.outputs import Output, plan_outputs
from walkover.recording.mcap import RecordingError, checked_recording_file

RECOVER_CHUNK_BYTES = 64 * 1024  # recover is not time-critical; a killed recover loses at most this much


def recover(broken: str, fixed: str, force: bool = False) -> dict:
    """Rewrite every complete record of a file without footer into a new, finished MCAP file.

    The output is streamed in small chunks, like a run's own recording, so a recover that is killed
    leaves a file that recover reads again.
    """
    from mcap.exceptions import McapError
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    checked_recording_file(broken)
    notes = plan_outputs([Output("-o", fixed, "mcap")], inputs=[broken], force=force)
    schemas, channels, messages, metas, atts = {}, {}, [], [], []
    complete = True
    with open(broken, "rb") as fh:
        try:
            for rec in StreamReader(fh, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append(rec)
                elif isinstance(rec, Metadata):
                    metas.append(rec)
                elif isinstance(rec, Attachment):
                    atts.append(rec)
        except (McapError, EOFError, struct.error, ValueError):
            complete = False  # the torn tail: everything before it is kept
    if not channels:
        raise RecordingError(f"{broken}: nothing to salvage (no complete channel records)")
    with open(fixed, "wb") as out:
        w = McapWriter(out, chunk_size=RECOVER_CHUNK_BYTES, compression=CompressionType.ZSTD)
        w.start(profile="", library=f"walkover {__version__} (recovered)")
        sid_map = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in schemas.items()}
        cid_map = {cid: w.register_channel(c.topic, c.message_encoding, sid_map.get(c.schema_id, 0), c.metadata)
                   for cid, c in channels.items()}
        for m in metas:
            w.add_metadata(m.name, m.metadata)
        for a in atts:
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        kept = 0
        for m in messages:
            if m.channel_id in cid_map:
                w.add_message(cid_map[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
                kept += 1
        w.add_metadata("recovered", {"from": os.path.basename(broken), "messages": str(kept),
                                     "source_was_complete": str(complete)})
        w.finish()
    return {"messages": kept, "channels": len(cid_map), "metadata": len(metas), "attachments": len(atts),
            "source_was_complete": complete, "notes": notes}

