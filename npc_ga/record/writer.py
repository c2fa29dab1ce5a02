"""BagWriter: a rosbag2 bag (MCAP or SQLite 3) that survives a kill after every generation.

Crash safety (see docs/record.md):
- MCAP: the pending chunk is closed before each GenerationSummary and at
  `end_generation`, and the file is flushed; data written before that point is
  complete chunks plus their message indexes. Only the summary section and the
  footer are missing after a kill, and `repair_bag` writes them.
- SQLite: WAL journal; one transaction per generation, committed (and the WAL
  checkpointed into the database file, without waiting for readers) at
  `end_generation`. A kill rolls back the unfinished generation only.
- Both: `metadata.yaml` is rewritten atomically at every `end_generation`, with
  the counts and (MCAP) the byte length of what was committed.
"""

from __future__ import annotations

import os
import struct
import time
import zlib
from collections import defaultdict
from io import BytesIO
from itertools import chain
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.storage_mcap import PendingChunk

from npc_ga.record import metadata
from npc_ga.record.errors import BagError
from npc_ga.record.msgtypes import get_npc_typestore
from npc_ga.record.topics import TOPIC_GENERATIONS, TOPICS, rosbags_qos

STORAGES = ("mcap", "sqlite3")
COMPRESSIONS = (None, "zstd")


# A Message record: opcode 0x05, record length, channel id, sequence (0, as rosbags
# writes it), log time and publish time, then the data.
_MESSAGE = struct.Struct("<BQHIQQ")
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
# _MESSAGE as a numpy record, for a block of Message records built at once (write_block)
_MESSAGE_ROW = np.dtype(
    [("opcode", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"), ("log", "<u8"), ("publish", "<u8")]
)
CHUNK_LIMIT = 2**20  # bytes: rosbags closes a chunk past this


def _write_chunk_crcs(store) -> None:
    """Make rosbags' MCAP writer close its chunks with their CRC-32 (it writes 0: "not computed").

    Every chunk, whoever closes it (rosbags at its size limit, or this writer at a
    generation's end), gets the CRC of its uncompressed records; readers then detect
    flipped bytes.
    """
    store.close_chunk = lambda: _close_chunk(store)


_RECORD = struct.Struct("<BQ")  # opcode, record length


def _close_chunk(store) -> None:
    """Close rosbags' pending MCAP chunk as its McapWriter.close_chunk does, to the byte, but with
    the chunk's CRC-32 filled in and each message index packed at once (test_record_roundtrip
    checks both against rosbags' own): the coordinator closes a chunk of a thousand messages
    every generation, and rosbags writes each index entry in two calls."""
    chunk, bio = store.chunk, store.bio
    data = chunk.bio.getvalue()
    compressed = store.compressor(data)
    compression = store.compression.encode()
    times = struct.pack("<QQ", chunk.message_start_time, chunk.message_end_time)
    body = b"".join(
        (
            times,
            struct.pack("<QII", len(data), zlib.crc32(data), len(compression)),
            compression,
            struct.pack("<Q", len(compressed)),
            compressed,
        )
    )
    chunk_start = bio.tell()
    bio.write(_RECORD.pack(0x06, len(body)))
    bio.write(body)
    chunk_end = bio.tell()
    offsets = []
    for cid, msgs in chunk.msgs.items():
        offsets.append(struct.pack("<HQ", cid, bio.tell()))
        entries = struct.pack(f"<HI{2 * len(msgs)}Q", cid, 16 * len(msgs), *chain.from_iterable(msgs))
        bio.write(_RECORD.pack(0x07, len(entries)))
        bio.write(entries)
    index = BytesIO()  # the Chunk Index record's body, which rosbags writes at close
    index.write(times)
    index.write(struct.pack("<QQI", chunk_start, chunk_end - chunk_start, 10 * len(offsets)))
    index.write(b"".join(offsets))
    index.write(struct.pack("<QI", bio.tell() - chunk_end, len(compression)))
    index.write(compression)
    index.write(struct.pack("<QQ", len(compressed), len(data)))
    store.chunks.append(index)
    store.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))


class BagWriter:
    """Record the messages of one run into a new bag directory at `path`.

    Args:
        path: bag directory to create; an existing path is refused.
        storage: 'mcap' (ROS 2 Jazzy's default) or 'sqlite3'.
        compression: None or 'zstd' (per chunk with MCAP, per message with SQLite).
        fsync: also survive power loss (fsync at every generation); a process
            kill is survived without it.

    Raises:
        BagError: the path exists, or storage / compression is unknown.
    """

    def __init__(self, path, storage: str = "mcap", compression: str | None = None, *, fsync: bool = False):
        self.path = Path(path)
        if storage not in STORAGES:
            raise BagError(self.path, f"storage={storage!r} is invalid: must be one of {STORAGES}")
        if compression not in COMPRESSIONS:
            raise BagError(self.path, f"compression={compression!r} is invalid: must be one of {COMPRESSIONS}")
        if self.path.exists():
            raise BagError(self.path, "exists already; a bag is never overwritten")
        self.storage = storage
        self.compression = compression
        self.fsync = fsync
        self.last_commit_s = 0.0  # duration of the last end_generation
        self._counts = {name: 0 for name in TOPICS}
        self._committed_counts = dict(self._counts)
        self._start, self._end = 2**63 - 1, 0
        self._committed_span = (0, 0)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=metadata.ROSBAG2_VERSION, storage_plugin=plugin)
        if compression == "zstd":
            mode = CompressionMode.STORAGE if storage == "mcap" else CompressionMode.MESSAGE
            self._writer.set_compression(mode, CompressionFormat.ZSTD)
        self._writer.open()
        self._store = self._writer.storage
        # uncompressed per message (MCAP compresses whole chunks): records written here
        self._fast_mcap = storage == "mcap"
        if storage == "mcap":
            _write_chunk_crcs(self._store)
        if storage == "sqlite3":
            conn = self._store.conn
            conn.commit()
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute(f"PRAGMA synchronous={'FULL' if fsync else 'OFF'}")
        store = get_npc_typestore()
        self._conns = {}
        for name, spec in TOPICS.items():
            self._conns[name] = self._writer.add_connection(
                name, spec.msgtype, typestore=store, offered_qos_profiles=rosbags_qos(name)
            )
        # each topic's metadata, rendered once for every rewrite of metadata.yaml
        self._topic_metadata = {
            name: metadata.topic_metadata(name, c.msgtype, c.digest, c.ext.offered_qos_profiles)
            for name, c in self._conns.items()
        }
        self._filename = self._store.path.name
        self._closed = False
        self._commit()  # an empty but readable bag from the start

    # -- writing -------------------------------------------------------------

    def write(self, topic: str, data: bytes, t_ns: int) -> None:
        """Append one message: CDR bytes `data` of `topic`'s type, stamped `t_ns` (ns since epoch)."""
        self._append(self._connection(topic, t_ns), topic, data, t_ns)

    def write_many(self, records, t_ns: int) -> None:
        """Append messages in order, each (topic, CDR bytes), all stamped `t_ns`, with the checks
        made once a topic: the coordinator records a generation this way, one or two records per individual."""
        records = list(records)
        conns = {topic: self._connection(topic, t_ns) for topic in {topic for topic, _ in records}}
        if self._fast_mcap and TOPIC_GENERATIONS not in conns:
            self._write_mcap_messages(records, conns, t_ns)
            return
        for topic, data in records:
            self._append(conns[topic], topic, data, t_ns)

    def write_block(self, topic: str, data: bytes, sizes, t_ns: int) -> None:
        """Append len(sizes) messages of `topic`, all stamped `t_ns`, whose CDR follow one another
        in `data`, sizes[k] bytes each: what write_many of them appends, to the byte, with the MCAP
        records built as arrays (a generation's evaluations: a thousand records of one topic)."""
        sizes = np.asarray(sizes, dtype=np.int64)
        if sizes.ndim != 1 or (sizes < 0).any() or int(sizes.sum()) != len(data):
            raise BagError(self.path, f"write_block(): sizes that add up to {int(sizes.sum())}, not {len(data)} bytes")
        conn = self._connection(topic, t_ns)
        if not self._fast_mcap or topic == TOPIC_GENERATIONS:
            ends = np.cumsum(sizes).tolist()
            self.write_many([(topic, data[a:b]) for a, b in zip([0] + ends[:-1], ends)], t_ns)
            return
        store, cid = self._store, conn.id
        blob = np.frombuffer(data, np.uint8)
        spans = sizes + _MESSAGE.size  # each record's bytes in the chunk
        k, n, taken = 0, len(sizes), 0
        while k < n:
            chunk = store.chunk
            pos = chunk.bio.tell()
            # the records that start within the limit, as _write_mcap_messages takes them
            starts = pos + np.cumsum(spans[k:]) - spans[k:]
            m = int(np.searchsorted(starts, CHUNK_LIMIT, side="right"))
            if m:
                part = slice(k, k + m)
                head = np.zeros(m, _MESSAGE_ROW)
                head["opcode"], head["length"], head["channel"] = 0x05, _MESSAGE_FIELDS + sizes[part], cid
                head["log"] = head["publish"] = t_ns
                body = int(sizes[part].sum())
                out = np.empty(int(spans[part].sum()), np.uint8)
                is_head = np.zeros(out.size, bool)
                is_head[((starts[:m] - pos)[:, None] + np.arange(_MESSAGE.size)).reshape(-1)] = True
                out[is_head] = head.view(np.uint8)
                out[~is_head] = blob[taken : taken + body]
                chunk.bio.write(out.data)
                chunk.msgs[cid].extend(zip([t_ns] * m, starts[:m].tolist()))
                store.channel_stats[cid] += m
                self._writer.counts[cid] += m
                self._counts[topic] += m
                chunk.message_start_time = min(chunk.message_start_time, t_ns)
                chunk.message_end_time = max(chunk.message_end_time, t_ns)
                k, taken, pos = k + m, taken + body, pos + out.size
            if pos > CHUNK_LIMIT:
                store.close_chunk()
        if n:
            self._stamp_mcap(t_ns)

    def _stamp_mcap(self, t_ns: int) -> None:
        """Widen the file's and the bag's time range to `t_ns`, once records stamped so were appended."""
        store, writer = self._store, self._writer
        store.message_start_time = min(store.message_start_time, t_ns)
        store.message_end_time = max(store.message_end_time, t_ns)
        writer.min_timestamp = min(writer.min_timestamp, t_ns)
        writer.max_timestamp = max(writer.max_timestamp, t_ns)
        self._start, self._end = min(self._start, t_ns), max(self._end, t_ns)

    def _connection(self, topic: str, t_ns: int):
        """Return `topic`'s connection, once the writer, the topic and the stamp `t_ns` are checked."""
        if self._closed:
            raise BagError(self.path, "write() after close()")
        conn = self._conns.get(topic)
        if conn is None:
            raise BagError(self.path, f"topic={topic!r} is not an npc_ga topic: must be one of {tuple(TOPICS)}")
        if not isinstance(t_ns, int) or t_ns < 0:
            raise BagError(self.path, f"t_ns={t_ns!r} is invalid: must be an int >= 0")
        return conn

    def _append(self, conn, topic: str, data: bytes, t_ns: int) -> None:
        if self.storage == "mcap" and topic == TOPIC_GENERATIONS and self._store.chunk.msgs:
            # summaries get chunks of their own: a reader of summaries skips the genomes
            self._store.close_chunk()
        if self._fast_mcap:
            self._write_mcap_messages([(topic, data)], {topic: conn}, t_ns)
            return
        self._writer.write(conn, t_ns, data)
        self._counts[topic] += 1
        if t_ns < self._start:
            self._start = t_ns
        if t_ns > self._end:
            self._end = t_ns

    def _write_mcap_messages(self, records: list, conns: dict, t_ns: int) -> None:
        """Append Message records to the open chunk, all stamped `t_ns` (a summary's own chunk is
        opened before, by _append): what rosbags' Writer.write does for each, to the byte
        (test_record_roundtrip checks it), with one write and one set of time stamps per chunk.
        A chunk is closed past CHUNK_LIMIT, after the record that passes it, as rosbags does.

        The coordinator writes one or two records per individual; through rosbags they cost
        it more than building the genome's message."""
        store, writer, counts = self._store, self._writer, self._counts
        ids = {topic: conn.id for topic, conn in conns.items()}
        k = 0
        while k < len(records):
            chunk = store.chunk
            bio, index, pos = chunk.bio, chunk.msgs, chunk.bio.tell()
            parts = []
            while k < len(records) and pos <= CHUNK_LIMIT:
                topic, data = records[k]
                cid = ids[topic]
                index[cid].append((t_ns, pos))
                parts += (_MESSAGE.pack(0x05, _MESSAGE_FIELDS + len(data), cid, 0, t_ns, t_ns), data)
                pos += _MESSAGE.size + len(data)
                store.channel_stats[cid] += 1
                writer.counts[cid] += 1
                counts[topic] += 1
                k += 1
            bio.write(b"".join(parts))
            chunk.message_start_time = min(chunk.message_start_time, t_ns)
            chunk.message_end_time = max(chunk.message_end_time, t_ns)
            if pos > CHUNK_LIMIT:
                store.close_chunk()
        if records:
            self._stamp_mcap(t_ns)

    def end_generation(self) -> None:
        """Make everything written so far survive a kill of this process from now on."""
        if self._closed:
            raise BagError(self.path, "end_generation() after close()")
        t0 = time.perf_counter()
        self._commit()
        self.last_commit_s = time.perf_counter() - t0

    def _commit(self) -> None:
        if self.storage == "mcap":
            store = self._store
            if store.chunk.bio.tell():
                if not store.chunk.msgs:  # only schema and channel records: no time range
                    store.chunk.message_start_time = store.chunk.message_end_time = 0
                store.close_chunk()
            store.bio.flush()
            if self.fsync:
                os.fsync(store.bio.fileno())
            committed = {"committed_bytes": store.bio.tell()}
        else:
            conn = self._store.conn
            conn.commit()
            # PASSIVE never waits for readers; what it cannot copy stays in the WAL,
            # where every SQLite reader finds it
            conn.execute("PRAGMA wal_checkpoint(PASSIVE)")
            committed = {}
        self._committed_counts = dict(self._counts)
        self._committed_span = (self._start, self._end)
        self._write_metadata(committed)

    def _write_metadata(self, custom: dict) -> None:
        topics = [metadata.counted(block, self._committed_counts[name]) for name, block in self._topic_metadata.items()]
        mode = ""
        if self.compression == "zstd" and self.storage == "sqlite3":
            mode = "message"
        info = metadata.build(
            storage=self.storage,
            filename=self._filename,
            topics=topics,
            start=self._committed_span[0],
            end=self._committed_span[1],
            compression_mode=mode,
            compression_format="zstd" if mode else "",
            # the complete generations, as readers and repair count them: one summary each
            custom={"generations": self._committed_counts[TOPIC_GENERATIONS], **custom},
        )
        metadata.write(self.path, info, fsync=self.fsync)

    # -- closing -------------------------------------------------------------

    def close(self) -> None:
        """Commit the rest, write the storage's index and the final metadata.yaml."""
        if self._closed:
            return
        self._closed = True
        if self.storage == "sqlite3":
            conn = self._store.conn
            conn.commit()
            conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            # a finished bag is a plain rollback-journal database, as rosbag2 writes it
            conn.execute("PRAGMA journal_mode=DELETE")
        self._writer.close()  # rosbags writes the MCAP summary and its own metadata.yaml
        self._committed_counts = dict(self._counts)
        self._committed_span = (self._start, self._end)
        custom = {"closed": "true"}
        if self.storage == "mcap":
            custom["committed_bytes"] = (self.path / self._filename).stat().st_size
        self._write_metadata(custom)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        # close normally even on an exception: the generations recorded are the run's record
        self.close()
        return False
