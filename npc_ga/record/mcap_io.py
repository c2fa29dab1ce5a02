"""A small MCAP scanner that tolerates a torn tail, and the tail rewrite of `repair_bag`.

rosbags' own MCAP reader needs the footer that its writer puts down on close; a
killed writer leaves none. This module walks the data section record by record,
keeps every complete chunk, and can close such a file the way rosbags' writer
would (message indexes, DataEnd, summary, footer), so that every MCAP reader
accepts it again.
"""

from __future__ import annotations

import bisect
import heapq
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from typing import BinaryIO

from backports import zstd

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS = 0x06, 0x07, 0x08, 0x0B
OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0C, 0x0D, 0x0E, 0x0F
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQI")  # start, end, uncompressed size, crc
_MSG_HEAD = struct.Struct("<HIQQ")  # channel, sequence, log time, publish time


class McapFormatError(Exception):
    """The file is not MCAP, or its head is damaged (the caller names the path)."""


@dataclass
class Chunk:
    """One complete chunk record of the data section."""

    offset: int  # file offset of the record's opcode
    length: int  # whole record: opcode + length + body
    start_time: int
    end_time: int
    uncompressed_size: int
    crc: int
    compression: str
    data_offset: int  # file offset of the compressed bytes
    compressed_size: int
    # channel id -> [(log time, offset in the uncompressed chunk)], from the message index
    # records after the chunk; None when they are torn (then built by decompressing)
    index: dict[int, list[tuple[int, int]]] | None = None
    index_offsets: dict[int, int] = field(default_factory=dict)
    index_end: int = 0  # file offset after the last complete message index record

    @property
    def end(self) -> int:
        """File offset after the chunk record."""
        return self.offset + self.length


@dataclass
class Scan:
    """Structure of an MCAP file's data section as far as it is complete."""

    size: int
    data_start: int
    chunks: list[Chunk]
    schemas: dict[int, tuple[str, str, str]]  # id -> name, encoding, text
    channels: dict[int, tuple[int, str, str, bytes]]  # id -> schema id, topic, encoding, metadata
    complete_end: int  # file offset after the last complete record of the data section
    data_end_found: bool  # a DataEnd record closes the data section
    footer_ok: bool  # the file ends with a footer and magic
    problem: str = ""  # why scanning stopped early ('' if it reached DataEnd)


def _read_record(bio: BinaryIO, size: int) -> tuple[int, int, int] | None:
    """Return (opcode, body offset, body length) of the record at the position, or None if torn."""
    pos = bio.tell()
    head = bio.read(9)
    if len(head) < 9:
        return None
    length = _U64.unpack_from(head, 1)[0]
    if pos + 9 + length > size:
        return None
    return head[0], pos + 9, length


def _string(buf: memoryview | bytes, off: int) -> tuple[str, int]:
    n = _U32.unpack_from(buf, off)[0]
    return bytes(buf[off + 4 : off + 4 + n]).decode(), off + 4 + n


def _parse_defs(buf: bytes, op: int, schemas: dict, channels: dict) -> None:
    if op == OP_SCHEMA:
        sid = _U16.unpack_from(buf, 0)[0]
        name, off = _string(buf, 2)
        enc, off = _string(buf, off)
        text, off = _string(buf, off)
        schemas[sid] = (name, enc, text)
    elif op == OP_CHANNEL:
        cid, sid = struct.unpack_from("<HH", buf, 0)
        topic, off = _string(buf, 4)
        enc, off = _string(buf, off)
        n = _U32.unpack_from(buf, off)[0]
        channels[cid] = (sid, topic, enc, bytes(buf[off + 4 : off + 4 + n]))


def scan(bio: BinaryIO) -> Scan:
    """Walk the data section of an MCAP file, stopping at the first incomplete or odd record."""
    bio.seek(0, 2)
    size = bio.tell()
    bio.seek(0)
    if bio.read(8) != MAGIC:
        raise McapFormatError("not an MCAP file (bad magic)")
    rec = _read_record(bio, size)
    if rec is None or rec[0] != OP_HEADER:
        raise McapFormatError("MCAP header record is missing or truncated")
    bio.seek(rec[1] + rec[2])
    data_start = bio.tell()
    chunks: list[Chunk] = []
    schemas: dict = {}
    channels: dict = {}
    complete_end = data_start
    data_end_found = False
    problem = ""
    while True:
        pos = bio.tell()
        if pos == size:
            problem = f"file ends at byte {size} without DataEnd record"
            break
        rec = _read_record(bio, size)
        if rec is None:
            problem = f"torn record at byte {pos} of {size}"
            break
        op, body, length = rec
        if op == OP_CHUNK:
            if length < 40:
                problem = f"invalid chunk record at byte {pos}"
                break
            head = bio.read(32)
            start, end, usize, crc = _CHUNK_HEAD.unpack_from(head, 0)
            clen = _U32.unpack_from(head, 28)[0]
            comp = bio.read(clen).decode(errors="replace")
            csize = _U64.unpack(bio.read(8))[0]
            data_offset = bio.tell()
            if data_offset + csize > body + length:
                problem = f"chunk at byte {pos} claims more data than its record holds"
                break
            chunks.append(Chunk(pos, 9 + length, start, end, usize, crc, comp, data_offset, csize))
            chunks[-1].index = {}
            chunks[-1].index_end = body + length
        elif op == OP_MESSAGE_INDEX:
            if not chunks or chunks[-1].index_end != pos:
                problem = f"message index at byte {pos} follows no chunk"
                break
            buf = bio.read(length)
            cid = _U16.unpack_from(buf, 0)[0]
            n = _U32.unpack_from(buf, 2)[0]
            entries = [struct.unpack_from("<QQ", buf, 6 + 16 * i) for i in range(n // 16)]
            chunks[-1].index[cid] = entries
            chunks[-1].index_offsets[cid] = pos
            chunks[-1].index_end = body + length
        elif op in (OP_SCHEMA, OP_CHANNEL):
            _parse_defs(bio.read(length), op, schemas, channels)
        elif op == OP_DATA_END:
            complete_end = body + length
            data_end_found = True
            break
        elif op in (OP_FOOTER, OP_HEADER) or op == 0 or op > 0x0F:
            problem = f"unexpected record 0x{op:02x} at byte {pos}"
            break
        # other records (top-level messages, attachments, metadata) are kept but unused
        bio.seek(body + length)
        complete_end = body + length
    if chunks and not data_end_found:
        # the records after the last chunk may be a torn part of its message index:
        # rebuild that index from the chunk itself (see complete_definitions)
        last = chunks[-1]
        last.index, last.index_offsets, last.index_end = None, {}, last.end
    footer_ok = False
    if data_end_found and size >= 37 + 8:
        bio.seek(size - 8)
        footer_ok = bio.read(8) == MAGIC
    return Scan(size, data_start, chunks, schemas, channels, complete_end, data_end_found, footer_ok, problem)


def chunk_bytes(bio: BinaryIO, chunk: Chunk) -> bytes:
    """Return the uncompressed content of `chunk`."""
    bio.seek(chunk.data_offset)
    raw = bio.read(chunk.compressed_size)
    if chunk.compression == "":
        data = raw
    elif chunk.compression == "zstd":
        data = zstd.decompress(raw)
    else:
        raise McapFormatError(f"unsupported chunk compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise McapFormatError(
            f"chunk at byte {chunk.offset} decompresses to {len(data)} bytes, not {chunk.uncompressed_size}"
        )
    if chunk.crc and zlib.crc32(data) != chunk.crc:  # 0: written without a CRC
        raise McapFormatError(f"chunk at byte {chunk.offset} fails its CRC-32 check: its bytes changed")
    return data


def check_chunks(bio: BinaryIO, chunks: list[Chunk]) -> None:
    """Read every chunk once, checking its size and CRC-32.

    Raises:
        McapFormatError: the first chunk that fails, named by its byte offset.
    """
    for chunk in chunks:
        chunk_bytes(bio, chunk)


def chunk_records(data: bytes) -> Iterator[tuple[int, int, int, int]]:
    """Yield (opcode, record offset, body offset, body length) of the records inside a chunk."""
    off = 0
    size = len(data)
    while off < size:
        if off + 9 > size:
            raise McapFormatError("torn record inside a chunk")
        op = data[off]
        length = _U64.unpack_from(data, off + 1)[0]
        if off + 9 + length > size:
            raise McapFormatError("record overruns its chunk")
        yield op, off, off + 9, length
        off += 9 + length


def complete_definitions(bio: BinaryIO, sc: Scan) -> None:
    """Fill schemas and channels from the chunks (rosbags writes them inside the first chunk)."""
    for chunk in sc.chunks:
        needed = set(chunk.index or {}) - set(sc.channels)
        if not needed and chunk.index is not None and sc.channels:
            continue
        data = chunk_bytes(bio, chunk)
        for op, _, body, length in chunk_records(data):
            if op in (OP_SCHEMA, OP_CHANNEL):
                _parse_defs(data[body : body + length], op, sc.schemas, sc.channels)
        if chunk.index is None or not chunk.index:
            chunk.index = build_index(data)


def build_index(data: bytes) -> dict[int, list[tuple[int, int]]]:
    """Return channel id -> [(log time, offset)] of the messages in uncompressed chunk `data`."""
    index: dict[int, list[tuple[int, int]]] = {}
    for op, off, body, _ in chunk_records(data):
        if op == OP_MESSAGE:
            cid, _, log_time, _ = _MSG_HEAD.unpack_from(data, body)
            index.setdefault(cid, []).append((log_time, off))
    return index


class ChunkTimes:
    """The chunks of a file ordered by start time, to find the ones that overlap a time
    window in O(log n): a reader that asks for every generation of a long bag in turn
    would otherwise look at every chunk for each one, quadratic in the bag's length."""

    def __init__(self, chunks: list[Chunk]):
        self.chunks = chunks
        self.order = sorted(range(len(chunks)), key=lambda i: chunks[i].start_time)
        self.starts = [chunks[i].start_time for i in self.order]
        self.max_end = []  # the latest end time among the chunks up to each position
        latest = -1
        for i in self.order:
            latest = max(latest, chunks[i].end_time)
            self.max_end.append(latest)

    def overlapping(self, start=None, stop=None) -> list[int]:
        """Return the indices of the chunks with start_time < stop and end_time >= start, by start time."""
        lo = 0 if start is None else bisect.bisect_left(self.max_end, start)
        hi = len(self.order) if stop is None else bisect.bisect_left(self.starts, stop)
        chunks = self.chunks
        return [i for i in self.order[lo:hi] if start is None or chunks[i].end_time >= start]


def iter_messages(
    bio: BinaryIO,
    chunks: list[Chunk],
    channel_ids: set[int],
    start=None,
    stop=None,
    times: ChunkTimes | None = None,
):
    """Yield (channel id, log time, data) of `channel_ids` in time order (write order on ties).

    Chunks are opened lazily in order of their start time, so memory stays at a
    few chunks however long the file is. `times`, the ChunkTimes of `chunks`, finds
    the chunks of a window without looking at the others.
    """
    times = times or ChunkTimes(chunks)
    wanted = [
        (chunks[i].start_time, i, chunks[i])
        for i in times.overlapping(start, stop)
        if chunks[i].index is None or any(cid in chunks[i].index for cid in channel_ids)
    ]
    heap: list = []
    pos = 0

    def load(order: int, chunk: Chunk):
        data = chunk_bytes(bio, chunk)
        items = []
        for op, _, body, length in chunk_records(data):
            if op == OP_MESSAGE:
                cid, _, log_time, _ = _MSG_HEAD.unpack_from(data, body)
                if cid in channel_ids and (start is None or log_time >= start) and (stop is None or log_time < stop):
                    items.append((log_time, order, len(items), cid, data[body + 22 : body + length]))
        items.sort(key=lambda x: (x[0], x[2]))
        return items

    while pos < len(wanted) or heap:
        while pos < len(wanted) and (not heap or wanted[pos][0] <= heap[0][0]):
            _, order, chunk = wanted[pos]
            pos += 1
            for item in load(order, chunk):
                heapq.heappush(heap, item)
        if heap:
            t, _, _, cid, data = heapq.heappop(heap)
            yield cid, t, data


# --- writing the tail of a repaired file (the layout of rosbags' McapWriter.close) ---


def _w_record(out: BytesIO, op: int, body: bytes) -> None:
    out.write(bytes([op]))
    out.write(_U64.pack(len(body)))
    out.write(body)


def _w_string(b: BytesIO, s: str) -> None:
    data = s.encode()
    b.write(_U32.pack(len(data)))
    b.write(data)


def _schema_body(sid, schema) -> bytes:
    b = BytesIO()
    b.write(_U16.pack(sid))
    for s in schema:
        _w_string(b, s)
    return b.getvalue()


def _channel_body(cid, channel) -> bytes:
    sid, topic, enc, meta = channel
    b = BytesIO()
    b.write(struct.pack("<HH", cid, sid))
    _w_string(b, topic)
    _w_string(b, enc)
    b.write(_U32.pack(len(meta)))
    b.write(meta)
    return b.getvalue()


def close_file(bio: BinaryIO, sc: Scan, keep: list[Chunk], rosbag2_metadata: str) -> None:
    """Truncate the file after the chunks `keep` (a prefix of sc.chunks) and write summary and footer.

    Missing message index records of the last kept chunk are written anew; call
    complete_definitions first so that every kept chunk has its index.
    """
    last = keep[-1] if keep else None
    cut = last.index_end if last is not None else sc.data_start
    bio.seek(cut)
    bio.truncate()
    tail = BytesIO()
    base = cut
    if last is not None and not last.index_offsets and last.index:
        for cid, entries in sorted(last.index.items()):
            last.index_offsets[cid] = base + tail.tell()
            body = (
                _U16.pack(cid) + _U32.pack(16 * len(entries)) + b"".join(struct.pack("<QQ", t, o) for t, o in entries)
            )
            _w_record(tail, OP_MESSAGE_INDEX, body)
        last.index_end = base + tail.tell()
    metadata_start = base + tail.tell()
    b = BytesIO()
    _w_string(b, "rosbag2")
    sub = BytesIO()
    _w_string(sub, "serialized_metadata")
    _w_string(sub, rosbag2_metadata)
    b.write(_U32.pack(sub.tell()))
    b.write(sub.getvalue())
    _w_record(tail, OP_METADATA, b.getvalue())
    metadata_end = base + tail.tell()
    _w_record(tail, OP_DATA_END, _U32.pack(0))
    schema_start = base + tail.tell()
    for sid, schema in sorted(sc.schemas.items()):
        _w_record(tail, OP_SCHEMA, _schema_body(sid, schema))
    channel_start = base + tail.tell()
    for cid, channel in sorted(sc.channels.items()):
        _w_record(tail, OP_CHANNEL, _channel_body(cid, channel))
    chunk_start = base + tail.tell()
    counts: dict[int, int] = {}
    for c in keep:
        for cid, entries in (c.index or {}).items():
            counts[cid] = counts.get(cid, 0) + len(entries)
        b = BytesIO()
        b.write(struct.pack("<QQQQ", c.start_time, c.end_time, c.offset, c.length))
        offs = sorted(c.index_offsets.items())
        b.write(_U32.pack(10 * len(offs)))
        for cid, off in offs:
            b.write(struct.pack("<HQ", cid, off))
        b.write(_U64.pack(c.index_end - c.end))
        _w_string(b, c.compression)
        b.write(struct.pack("<QQ", c.compressed_size, c.uncompressed_size))
        _w_record(tail, OP_CHUNK_INDEX, b.getvalue())
    metadata_index_start = base + tail.tell()
    b = BytesIO()
    b.write(struct.pack("<QQ", metadata_start, metadata_end - metadata_start))
    _w_string(b, "rosbag2")
    _w_record(tail, OP_METADATA_INDEX, b.getvalue())
    statistics_start = base + tail.tell()
    times = [(c.start_time, c.end_time) for c in keep if c.index]
    b = BytesIO()
    b.write(struct.pack("<QHIIII", sum(counts.values()), len(sc.schemas), len(sc.channels), 0, 1, len(keep)))
    b.write(struct.pack("<QQ", min((t[0] for t in times), default=0), max((t[1] for t in times), default=0)))
    b.write(_U32.pack(10 * len(counts)))
    for cid, n in sorted(counts.items()):
        b.write(struct.pack("<HQ", cid, n))
    _w_record(tail, OP_STATISTICS, b.getvalue())
    summary_offset_start = base + tail.tell()
    for op, s, e in (
        (OP_SCHEMA, schema_start, channel_start),
        (OP_CHANNEL, channel_start, chunk_start),
        (OP_CHUNK_INDEX, chunk_start, metadata_index_start),
        (OP_METADATA_INDEX, metadata_index_start, statistics_start),
        (OP_STATISTICS, statistics_start, summary_offset_start),
    ):
        if e != s:
            _w_record(tail, OP_SUMMARY_OFFSET, bytes([op]) + struct.pack("<QQ", s, e - s))
    _w_record(tail, OP_FOOTER, struct.pack("<QQI", schema_start, summary_offset_start, 0))
    tail.write(MAGIC)
    bio.write(tail.getvalue())
    bio.flush()
