"""`flame-sim recover BROKEN.mcap FIXED.mcap`: a recording cut short, made whole again.

A process killed hard (kill -9, power loss, out of memory) leaves an MCAP file without its
summary and footer: readers that start from the index (rosbags' AnyReader, `mcap.make_reader`,
Foxglove) refuse it. Its flushed chunks are still intact, and MCAP is a stream of records, so
this reads the file front to back (`StreamReader`, chunk CRCs checked), keeps every schema,
channel, metadata record, attachment and message up to the first record that is incomplete or
damaged, and writes them into a new chunked, indexed file. FIXED is written beside itself under
a temporary name and renamed into place only when complete, so it is never left half written.
A rosbag2 directory holding one .mcap file is accepted as BROKEN.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType, Writer


class RecoverError(Exception):
    pass


def mcap_file_of(path) -> Path:
    """The .mcap file itself, or the single .mcap file inside a rosbag2 directory."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if len(files) != 1:
            raise RecoverError(f"{str(path)!r}: a rosbag2 directory with one .mcap file was "
                               f"expected, found {len(files)}")
        return files[0]
    if not path.is_file():
        raise RecoverError(f"{str(path)!r}: no such file")
    return path


def read_complete_records(path: Path):
    """(records, why the reading stopped): every record before the first incomplete one."""
    records = []
    size = path.stat().st_size
    with open(path, "rb") as fh:
        reader = StreamReader(fh, emit_chunks=False, validate_crcs=True,
                              record_size_limit=max(size, 1))
        try:
            for record in reader.records:
                records.append(record)
        except Exception as exc:  # noqa: B902 - the cut: a short read, a bad CRC or length
            return records, f"{type(exc).__name__}: {exc}".strip()
    return records, "the file was complete"


def write_recovered(records, out_path: Path) -> dict:
    """Write the kept records as a valid, indexed MCAP file; returns the counts."""
    header = next((r for r in records if isinstance(r, Header)), None)
    schema_ids, channel_ids, topics, counts = {}, {}, {}, {}
    metadata = attachments = 0
    with open(out_path, "wb") as fh:
        writer = Writer(fh, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
        writer.start(profile=header.profile if header else "ros2",
                     library=header.library if header and header.library else "flame_sim")
        for record in records:
            if isinstance(record, Schema) and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                               record.data)
            elif isinstance(record, Channel) and record.id not in channel_ids:
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                    dict(record.metadata))
                topics[record.id] = record.topic
                counts.setdefault(record.topic, 0)
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(channel_ids[record.channel_id], record.log_time,
                                   record.data, record.publish_time, record.sequence)
                counts[topics[record.channel_id]] += 1
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
                metadata += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name,
                                      record.media_type, record.data)
                attachments += 1
        writer.finish()
    return {"messages": sum(counts.values()), "topics": counts, "metadata": metadata,
            "attachments": attachments}


def recover(broken, fixed) -> dict:
    """Rewrite every complete message of `broken` into `fixed`; returns what was kept."""
    source = mcap_file_of(broken)
    target = Path(fixed)
    if target.exists() and target.resolve() == source.resolve():
        raise RecoverError("FIXED must be a new file, not the broken one")
    if not target.parent.is_dir():
        raise RecoverError(f"{str(target.parent)!r}: no such directory")
    with open(source, "rb") as fh:
        if fh.read(8) != b"\x89MCAP0\r\n":
            raise RecoverError(f"{str(source)!r}: not an MCAP file (bad magic bytes)")
    records, stopped = read_complete_records(source)
    if not any(isinstance(r, Message) for r in records):
        raise RecoverError(f"{str(source)!r}: no complete message to recover ({stopped})")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    os.close(fd)
    try:
        counts = write_recovered(records, Path(tmp))
        os.replace(tmp, target)
    except BaseException:
        os.unlink(tmp)
        raise
    return {"broken": str(source), "fixed": str(target), "recovered_messages": counts["messages"],
            "topics": counts["topics"], "metadata_records": counts["metadata"],
            "attachments": counts["attachments"], "stopped_at": stopped}


def main(args) -> int:
    try:
        result = recover(args.broken, args.fixed)
    except (RecoverError, OSError) as exc:
        print(f"flame-sim recover: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(result))
    return 0
