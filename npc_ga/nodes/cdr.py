"""CDR of the coordinator's hot messages, written and read directly: genomes, recipes, evaluations.

The coordinator sends and records every individual's genome and records every
answer. Built as rclpy message objects and serialized by rclpy, each costs tens of
microseconds of Python-to-C conversion per message (bench/coordinator_capacity.py);
written here with struct and the genome's raw bytes, the same bytes cost a few.
They are the bytes rclpy writes, to the byte (test/nodes/test_cdr.py checks it
against serialize_message): the bag and the wire are unchanged.

The encoding is ROS 2's: little-endian plain CDR (XCDR1) after the encapsulation
header 00 01 00 00. Every primitive is aligned to its size from the start of the
data (after the header), strings are a uint32 length counting a closing NUL,
then the UTF-8 bytes and the NUL, and sequences a uint32 count, then the elements.
A nested message has no alignment of its own: its fields align from the same
start, so a Genome inside a batch is laid out by where it falls.
"""

from __future__ import annotations

import functools
import struct
from typing import NamedTuple

import numpy as np

from npc_ga.nodes import _evaluations

HEADER = b"\x00\x01\x00\x00"  # little-endian CDR, as rmw writes it
_U32 = struct.Struct("<I")
_U32X2 = struct.Struct("<II")
_U32X3 = struct.Struct("<III")
_U32X4 = struct.Struct("<IIII")
_U64 = struct.Struct("<Q")
_U64_U32 = struct.Struct("<QI")
_PARENTS = [struct.Struct(f"<I{k}i") for k in range(3)]  # count, then none, one or two parents
_ZERO = bytes(8)
UINT64_MAX = 2**64 - 1


def _pad(buf: bytearray, align: int) -> None:
    """Pad `buf` (header included) so that the next field starts at a multiple of `align` of the data."""
    gap = -(len(buf) - 4) % align
    if gap:
        buf += _ZERO[:gap]


def _string(buf: bytearray, text: bytes) -> None:
    _pad(buf, 4)
    buf += _U32.pack(len(text) + 1)
    buf += text
    buf += b"\x00"


class _Strings(dict):
    """A string's CDR (length, bytes, NUL) by text, padded to 4 bytes if `padded`: a run has few distinct ones."""

    def __init__(self, padded: bool):
        super().__init__()
        self.padded = padded

    def __missing__(self, text: str) -> bytes:
        raw = text.encode()
        out = _U32.pack(len(raw) + 1) + raw + b"\x00"
        if self.padded:
            out += _ZERO[: -len(out) % 4]
        self[text] = out
        return out


_STRINGS = _Strings(padded=True)  # strings followed by a 4-byte field
_LAST_STRINGS = _Strings(padded=False)  # a message's last field: no padding after it


def _genome(buf: bytearray, run_id: str, generation: int, candidate, worker: str, attempt: int) -> None:
    """Append one Genome (the fields genome_msg sets) at the end of `buf`.

    A string padded for the 4-byte field after it is a whole number of 4-byte
    words, so after the first field only the uint64 growth seed can need padding.
    """
    genome = candidate.genome
    if genome.dtype != np.float32 or not genome.flags.c_contiguous:
        genome = np.ascontiguousarray(genome, dtype=np.float32)
    genes, size = genome.shape
    strings = _STRINGS
    _pad(buf, 4)
    buf += strings[run_id]
    buf += _U32X2.pack(generation, candidate.index)
    buf += strings[worker]
    buf += _U32X3.pack(attempt, genes, size // 3)  # body_count: 0 for a controller, one parameter per gene
    if (len(buf) - 4) % 8:
        buf += _ZERO[:4]
    buf += _U64_U32.pack(int(candidate.growth_seed) & UINT64_MAX, genome.size)
    buf += genome.data
    parents = candidate.parents
    buf += _PARENTS[len(parents)].pack(len(parents), *parents)
    buf += _LAST_STRINGS[candidate.operator]


def genome(run_id: str, generation: int, candidate, worker: str, attempt: int) -> bytes:
    """Return the CDR of the Genome message that sends `candidate` to `worker` (messages.genome_msg)."""
    buf = bytearray(HEADER)
    _genome(buf, run_id, int(generation), candidate, worker, int(attempt))
    return bytes(buf)


def genome_batch(run_id: str, generation: int, sends, episodes=(), nonce: int = 0) -> bytes:
    """Return the CDR of a GenomeBatch of genomes, with nothing revoked and an empty mac.

    Args:
        run_id, generation: the run and generation of every genome.
        sends: (candidate, worker, attempt) per genome, in order.
        episodes: the episode of each genome (episode tasks), or none.
        nonce: the batch's nonce (an authenticated run signs the bytes afterwards).
    """
    buf = bytearray(HEADER)
    buf += _U32.pack(len(sends))
    for candidate, worker, attempt in sends:
        _genome(buf, run_id, generation, candidate, worker, attempt)
    _pad(buf, 4)
    buf += _U32.pack(len(episodes))
    if episodes:
        buf += struct.pack(f"<{len(episodes)}I", *episodes)
    buf += _U32.pack(0)  # revoked: none
    _pad(buf, 8)
    buf += _U64.pack(nonce)
    buf += _U32.pack(0)  # mac: empty
    return bytes(buf)


def revocation_batch(run_id: str, generation: int, refs, nonce: int = 0) -> bytes:
    """Return the CDR of a GenomeBatch that only takes genomes back, with an empty mac.

    Args:
        run_id, generation: the run and generation of every genome revoked.
        refs: (individual, attempt, episode) per GenomeRef, in order.
        nonce: the batch's nonce (an authenticated run signs the bytes afterwards).
    """
    buf = bytearray(HEADER)
    buf += _U32X3.pack(0, 0, len(refs))  # no genomes, no episodes, then the revoked
    run = _STRINGS[run_id]  # a whole number of 4-byte words: every GenomeRef stays aligned
    for individual, attempt, episode in refs:
        buf += run
        buf += _U32X4.pack(generation, individual, attempt, episode)
    _pad(buf, 8)
    buf += _U64.pack(nonce)
    buf += _U32.pack(0)  # mac: empty
    return bytes(buf)


def recipe_batch(run_id: str, generation: int, individuals, attempts, episodes, hashes, nonce: int = 0) -> bytes:
    """Return the CDR of a RecipeBatch (recipe_wire.recipe_message's fields), with an empty mac.

    Args:
        individuals, attempts, episodes: uint32 values (episodes may be empty).
        hashes: uint64 values, one per individual.
    """
    buf = bytearray(HEADER)
    _string(buf, run_id.encode())
    _pad(buf, 4)
    buf += _U32.pack(generation)
    for values in (individuals, attempts, episodes):
        buf += _U32.pack(len(values))
        buf += np.asarray(values, dtype="<u4").tobytes()
    buf += _U32.pack(len(hashes))
    if len(hashes):
        _pad(buf, 8)
        buf += np.asarray(hashes, dtype="<u8").tobytes()
    _pad(buf, 8)
    buf += _U64.pack(nonce)
    buf += _U32.pack(0)  # mac: empty
    return bytes(buf)


def evaluation(msg) -> bytes:
    """Return the CDR of an Evaluation message (rclpy's serialize_message of it)."""
    run_id, worker, end_reason = msg.run_id.encode(), msg.worker.encode(), msg.end_reason.encode()
    # one pack per record: the bag holds one per individual, written by the coordinator
    layout = _layout(len(run_id), len(worker), len(end_reason), None)
    return layout.pack(HEADER, *_packed(msg, run_id, worker, end_reason))


def evaluation_batch_bytes(evaluations, episodes=(), nonce: int = 0) -> bytes:
    """Return the CDR of an EvaluationBatch, with an empty mac (a worker's answers).

    Args:
        evaluations: EvaluationFields (or Evaluation messages), in order.
        episodes: the episode task each answers, or none (whole genomes).
        nonce: the batch's nonce (an authenticated run signs the bytes afterwards).
    """
    parts = [HEADER, _U32.pack(len(evaluations))]
    pos = 4  # from the start of the data, after the header
    for e in evaluations:
        run_id, worker, end_reason = e.run_id.encode(), e.worker.encode(), e.end_reason.encode()
        layout = _layout(len(run_id), len(worker), len(end_reason), pos % 8)
        parts.append(layout.pack(*_packed(e, run_id, worker, end_reason)))
        pos += layout.size
    tail = bytearray(-pos % 4)
    tail += _U32.pack(len(episodes))
    if len(episodes):
        tail += struct.pack(f"<{len(episodes)}I", *episodes)
    tail += bytes(-(pos + len(tail)) % 8)
    tail += _U64.pack(nonce)
    tail += _U32.pack(0)  # mac: empty
    parts.append(tail)
    return b"".join(parts)


def _packed(e, run_id: bytes, worker: bytes, end_reason: bytes) -> tuple:
    """Return an Evaluation's values in the order of its layout (the strings already encoded)."""
    return (
        len(run_id) + 1,
        run_id,
        e.generation,
        e.individual,
        len(worker) + 1,
        worker,
        e.attempt,
        e.fitness,
        e.distance,
        e.steps,
        e.genes_appended,
        len(end_reason) + 1,
        end_reason,
        e.sim_time,
        e.wall_time,
    )


# (run id, worker, end reason bytes, where it starts) -> the Struct of that Evaluation
_EVALUATION_LAYOUTS: dict = {}


def _layout(run_id: int, worker: int, end_reason: int, start: int | None) -> struct.Struct:
    """Return the cached Struct of an Evaluation (see _evaluation_layout)."""
    key = (run_id, worker, end_reason, start)
    layout = _EVALUATION_LAYOUTS.get(key)
    if layout is None:
        if len(_EVALUATION_LAYOUTS) >= 1024:
            _EVALUATION_LAYOUTS.clear()
        layout = _EVALUATION_LAYOUTS[key] = _evaluation_layout(*key)
    return layout


# An Evaluation's fields in CDR order: name, struct code (s: a string's bytes and NUL), size
_EVALUATION_FIELDS = (
    ("n_run_id", "I", 4),
    ("run_id", "s", 0),
    ("generation", "I", 4),
    ("individual", "I", 4),
    ("n_worker", "I", 4),
    ("worker", "s", 0),
    ("attempt", "I", 4),
    ("fitness", "d", 8),
    ("distance", "d", 8),
    ("steps", "I", 4),
    ("genes_appended", "I", 4),
    ("n_end_reason", "I", 4),
    ("end_reason", "s", 0),
    ("sim_time", "d", 8),
    ("wall_time", "d", 8),
)


def _evaluation_offsets(run_id: int, worker: int, end_reason: int, start: int | None = None) -> tuple:
    """Return ([(name, code, size, offset)], size) of an Evaluation whose strings have these byte
    lengths: each field aligned as CDR aligns it, its offset from the record's first byte.

    `start` is where the record begins in its message, mod 8, from the end of the
    header (an element of a batch); None: a message of its own, its header first.
    """
    lengths = {"run_id": run_id + 1, "worker": worker + 1, "end_reason": end_reason + 1}
    if start is None:
        fields, pos, origin = [("header", "s", 4, 0)], 0, -4  # CDR aligns from the header's end
    else:
        fields, pos, origin = [], start, start
    for name, code, size in _EVALUATION_FIELDS:
        size = size or lengths[name]
        pos += -pos % (1 if code == "s" else size)
        fields.append((name, code, size, pos - origin))
        pos += size
    return fields, pos - origin


def _evaluation_layout(run_id: int, worker: int, end_reason: int, start: int | None = None) -> struct.Struct:
    """Return the Struct of an Evaluation whose strings have these byte lengths (_evaluation_offsets):
    its fields in order, the gaps as pad bytes; 's' takes a string with its NUL."""
    fields, _size = _evaluation_offsets(run_id, worker, end_reason, start)
    fmt, pos = ["<"], 0
    for _name, code, size, offset in fields:
        if offset > pos:
            fmt.append(f"{offset - pos}x")
        fmt.append(f"{size}s" if code == "s" else code)
        pos = offset + size
    return struct.Struct("".join(fmt))


def _evaluation_dtype(run_id: int, worker: int, end_reason: int) -> np.dtype:
    """Return the numpy dtype of an Evaluation message of its own (header first) whose strings have
    these byte lengths: an array of it holds, row by row, the bytes `evaluation` writes."""
    fields, size = _evaluation_offsets(run_id, worker, end_reason)
    kinds = {"I": "<u4", "d": "<f8"}
    return np.dtype(
        {
            "names": [name for name, *_ in fields],
            "formats": [f"S{size}" if code == "s" else kinds[code] for _, code, size, _ in fields],
            "offsets": [offset for *_, offset in fields],
            "itemsize": size,
        }
    )


def evaluation_block(rows: np.ndarray, texts: list) -> tuple[bytes, np.ndarray]:
    """Return the CDR of the Evaluation of each of `rows` (ROW, `text` indexing `texts`, (run id,
    worker, end reason) each), one after another in row order, and each one's size: `evaluation`
    of each, to the byte, built for each text at once.

    The coordinator records a generation's answers this way: built one by one, they cost
    more than the rest of recording them.
    """
    codes = rows["text"]
    sizes = np.zeros(len(rows), np.int64)
    groups = []
    for code in np.unique(codes).tolist():
        where = np.flatnonzero(codes == code)
        strings = [text.encode() for text in texts[code]]
        dtype = _evaluation_dtype(*(len(b) for b in strings))
        records = np.zeros(len(where), dtype)
        records["header"] = HEADER
        for name, data in zip(("run_id", "worker", "end_reason"), strings):
            records["n_" + name] = len(data) + 1
            records[name] = data  # its NUL is the zero after it
        chosen = rows[where]
        for name in ROW_NUMBERS:
            records[name] = chosen[name]
        sizes[where] = dtype.itemsize
        groups.append((where, records))
    starts = np.cumsum(sizes) - sizes
    out = np.empty(int(sizes.sum()), np.uint8)
    for where, records in groups:
        at = starts[where][:, None] + np.arange(records.dtype.itemsize)
        out[at.reshape(-1)] = records.view(np.uint8)
    return out.tobytes(), sizes


def evaluation_records(rows: np.ndarray, texts: list) -> list:
    """Return evaluation_block's records as one bytes object each, in row order."""
    data, sizes = evaluation_block(rows, texts)
    ends = np.cumsum(sizes).tolist()
    return [data[start:end] for start, end in zip([0] + ends[:-1], ends)]


class EvaluationFields(NamedTuple):
    """An Evaluation message's fields, read from its CDR (what the coordinator reads of an answer)."""

    run_id: str
    generation: int
    individual: int
    worker: str
    attempt: int
    fitness: float
    distance: float
    steps: int
    genes_appended: int
    end_reason: str
    sim_time: float
    wall_time: float


# The strings of the answers read (run id, worker, end reason, as bytes) -> as text: each
# batch repeats the same few, so a record costs a lookup, not three decodes.
_TEXTS: dict = {}
_fields = EvaluationFields._make


def _remember(cache: dict, key, value):
    """Store `value` under `key` in a cache of decoded strings, emptied past 1,024 entries; return it."""
    if len(cache) >= 1024:
        cache.clear()
    cache[key] = value
    return value


# the fewest bytes an Evaluation can take: three empty strings and its numbers
_EVAL_MIN = 3 * 5 + 4 * 4 + 4 * 8


class _Reader:
    """Reads CDR fields in order from `data`, checking every length against what is left."""

    def __init__(self, data: bytes):
        if len(data) < 8 or data[:2] != HEADER[:2]:
            raise ValueError("not little-endian CDR")
        self.data, self.pos = data, 4

    def align(self, size: int) -> None:
        self.pos += -(self.pos - 4) % size

    def u32(self) -> int:
        self.align(4)
        (value,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return value


def evaluation_batch(data: bytes) -> tuple[list, list]:
    """Return (evaluations, episodes) of an EvaluationBatch's CDR; the nonce and mac are left to auth.

    Each evaluation is an EvaluationFields, which the coordinator uses as it used
    the message object. Bytes that are no EvaluationBatch raise ValueError or
    struct.error (the coordinator drops and counts them).
    """
    r = _Reader(bytes(data))
    count = r.u32()
    data = r.data
    if count * _EVAL_MIN > len(data) - r.pos:
        raise ValueError(f"evaluations: {count} cannot fit in {len(data)} bytes")
    out = []
    for k in range(count):
        # The three string lengths fix the record's layout: read them where it puts them,
        # then the whole record in one unpack.
        start = r.pos
        try:
            p = start + (-(start - 4) % 4)
            (n_run,) = _U32.unpack_from(data, p)
            p += 4 + n_run
            p += -(p - 4) % 4 + 8  # generation, individual
            (n_worker,) = _U32.unpack_from(data, p)
            p += 4 + n_worker
            p += -(p - 4) % 4 + 4  # attempt
            p += -(p - 4) % 8 + 24  # fitness, distance, steps, genes_appended
            (n_end,) = _U32.unpack_from(data, p)
            if not (n_run and n_worker and n_end):
                raise ValueError(f"evaluations[{k}]: a string of 0 bytes (each ends in its NUL)")
            layout = _layout(n_run - 1, n_worker - 1, n_end - 1, (start - 4) % 8)
            values = layout.unpack_from(data, start)
        except struct.error:
            raise ValueError(f"evaluations[{k}] does not fit in the {len(data)} bytes of the message") from None
        r.pos = start + layout.size
        strings = values[1], values[5], values[12]  # run id, worker, end reason, each with its NUL
        texts = _TEXTS.get(strings)
        if texts is None:
            if strings[0][-1] or strings[1][-1] or strings[2][-1]:
                raise ValueError(f"evaluations[{k}]: a string that does not end in NUL")
            texts = _remember(_TEXTS, strings, tuple(b[:-1].decode() for b in strings))
        run_id, worker, end_reason = texts
        v = values
        out.append(_fields((run_id, v[2], v[3], worker, v[6], v[7], v[8], v[9], v[10], end_reason, v[13], v[14])))
    n = r.u32()
    if 4 * n > len(r.data) - r.pos:
        raise ValueError(f"episodes: {n} cannot fit in {len(r.data)} bytes")
    episodes = list(struct.unpack_from(f"<{n}I", r.data, r.pos))
    return out, episodes


# The numbers of one Evaluation, as the compiled reader (_evaluations.c, its row_t) writes them;
# `text` indexes the batch's distinct (run id, worker, end reason), `facts` holds FACTS bits.
ROW = np.dtype(
    {
        "names": [
            "fitness",
            "distance",
            "sim_time",
            "wall_time",
            "generation",
            "individual",
            "attempt",
            "steps",
            "genes_appended",
            "text",
            "facts",
        ],
        "formats": ["<f8"] * 4 + ["<u4"] * 7,
        "offsets": [0, 8, 16, 24, 32, 36, 40, 44, 48, 52, 56],
        "itemsize": 64,
    }
)
# ROW's fields that are an Evaluation's own numbers (not `text` or `facts`)
ROW_NUMBERS = tuple(name for name in ROW.names if name not in ("text", "facts"))
# What the reader notes of each record's numbers, as `facts` bits (_evaluations.c, its FACT_* values)
FACTS = {
    "fitness_inf": 1,
    "fitness_negative": 2,  # below 0, not NaN
    "distance_inf": 4,
    "distance_negative": 8,
    "time_bad": 16,  # sim_time or wall_time not finite, or below 0
}


_new_fields = functools.partial(tuple.__new__, EvaluationFields)  # EvaluationFields._make, without its checks

# as _TEXTS, for the strings the compiled reader returns (without their NULs)
_COLUMN_TEXTS: dict = {}


class EvaluationColumns(NamedTuple):
    """An EvaluationBatch's evaluations as columns: a ROW each, and their strings once each."""

    rows: np.ndarray
    texts: list  # (run id, worker, end reason) per distinct triple of the batch
    episodes: list

    def fields(self) -> list:
        """Return the evaluations as EvaluationFields, in order."""
        rows, texts = self.rows, self.texts
        if len(texts) == 1:  # a worker's batch of answers that all ended the same way
            run_ids, workers, ends = ([text] * len(rows) for text in texts[0])
        else:
            chosen = [texts[t] for t in rows["text"].tolist()]
            run_ids, workers, ends = ([text[k] for text in chosen] for k in range(3))
        c = {name: rows[name].tolist() for name in ROW_NUMBERS}
        numbers = (c[name] for name in EvaluationFields._fields[4:9])  # attempt, fitness, distance, steps, genes
        return list(
            map(
                _new_fields,
                zip(
                    run_ids,
                    c["generation"],
                    c["individual"],
                    workers,
                    *numbers,
                    ends,
                    c["sim_time"],
                    c["wall_time"],
                ),
            )
        )


def evaluation_columns(data: bytes) -> EvaluationColumns:
    """Return an EvaluationBatch's CDR as columns (what evaluation_batch reads, the same numbers).

    Read by the compiled reader (_evaluations.c); a batch of more distinct strings
    than it keeps (never a worker's: one run, one worker, a few end reasons) by
    evaluation_batch. Bytes that are no EvaluationBatch raise ValueError or struct.error.
    """
    data = bytes(data)
    read = _evaluations.read_evaluations(data)
    if read is None:
        evaluations, episodes = evaluation_batch(data)
        triples = {}
        rows = np.array(
            [
                (
                    e.fitness,
                    e.distance,
                    e.sim_time,
                    e.wall_time,
                    e.generation,
                    e.individual,
                    e.attempt,
                    e.steps,
                    e.genes_appended,
                    triples.setdefault((e.run_id, e.worker, e.end_reason), len(triples)),
                    0,
                )
                for e in evaluations
            ],
            dtype=ROW,
        )
        _evaluations.note_facts(rows)
        return EvaluationColumns(rows, list(triples), episodes)
    rows, raw, end = read
    texts = []
    for strings in raw:
        text = _COLUMN_TEXTS.get(strings)
        if text is None:
            text = _remember(_COLUMN_TEXTS, strings, tuple(b.decode() for b in strings))
        texts.append(text)
    r = _Reader(data)
    r.pos = end
    n = r.u32()
    if 4 * n > len(data) - r.pos:
        raise ValueError(f"episodes: {n} cannot fit in {len(data)} bytes")
    return EvaluationColumns(np.frombuffer(rows, dtype=ROW), texts, list(struct.unpack_from(f"<{n}I", data, r.pos)))
