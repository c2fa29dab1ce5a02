"""Read access to the one storage file of a bag, tolerant of a writer killed mid-generation."""

from __future__ import annotations

import sqlite3
import struct
from dataclasses import dataclass
from pathlib import Path

from backports import zstd

from npc_ga.record import mcap_io
from npc_ga.record.errors import BagError

SQLITE_MAGIC = b"SQLite format 3\x00"


@dataclass(frozen=True)
class Conn:
    """One topic of the storage file."""

    id: int
    topic: str
    msgtype: str
    digest: str  # type description hash ('' where the storage keeps none, as in MCAP)


class McapStore:
    """An MCAP file read by scanning its data section (no summary needed)."""

    storage = "mcap"

    def __init__(self, file: Path, bag: Path):
        self.file, self.bag = file, bag
        self.bio = open(file, "rb")
        try:
            self.scan = mcap_io.scan(self.bio)
            mcap_io.complete_definitions(self.bio, self.scan)
        except (mcap_io.McapFormatError, struct.error, zstd.ZstdError, UnicodeDecodeError) as exc:
            self.bio.close()
            raise BagError(file, f"not a readable MCAP file: {exc}") from None
        self.conns = [
            Conn(cid, topic, self.scan.schemas.get(sid, ("",))[0], "")
            for cid, (sid, topic, _, _) in sorted(self.scan.channels.items())
        ]
        self.clean = self.scan.data_end_found and self.scan.footer_ok
        self._times = mcap_io.ChunkTimes(self.scan.chunks)

    @property
    def readable_bytes(self) -> int:
        """Bytes from the start of the file to the end of the last complete record."""
        return self.scan.complete_end

    def counts(self) -> dict[int, int]:
        """Return messages per connection id."""
        out = {c.id: 0 for c in self.conns}
        for chunk in self.scan.chunks:
            for cid, entries in (chunk.index or {}).items():
                out[cid] = out.get(cid, 0) + len(entries)
        return out

    def messages(self, ids, start=None, stop=None):
        """Yield (connection id, t_ns, data) of connections `ids` in time order."""
        try:
            yield from mcap_io.iter_messages(self.bio, self.scan.chunks, set(ids), start, stop, self._times)
        except (mcap_io.McapFormatError, struct.error, zstd.ZstdError) as exc:
            raise BagError(self.file, f"corrupt chunk: {exc}") from None

    def verify(self) -> None:
        """Check every chunk's CRC-32 (readers otherwise check only the chunks they read).

        Raises:
            BagError: naming the file and the first chunk that fails.
        """
        try:
            mcap_io.check_chunks(self.bio, self.scan.chunks)
        except (mcap_io.McapFormatError, zstd.ZstdError) as exc:
            raise BagError(self.file, f"corrupt chunk: {exc}") from None

    def close(self) -> None:
        self.bio.close()


class SqliteStore:
    """A rosbag2 SQLite 3 database, opened as SQLite opens it (recovering WAL or journal)."""

    storage = "sqlite3"

    def __init__(self, file: Path, bag: Path, message_compression: bool = False):
        self.file, self.bag = file, bag
        self.zstd = message_compression
        with open(file, "rb") as f:
            head = f.read(100)
        if len(head) < 100 or not head.startswith(SQLITE_MAGIC):
            raise BagError(file, "not an SQLite 3 database (bad header)" if head else "empty file")
        wal = Path(f"{file}-wal")
        self.clean = not wal.exists() and not Path(f"{file}-journal").exists()
        if not wal.exists():
            # the header's page count says how long a complete database file is
            page_size = struct.unpack(">H", head[16:18])[0]
            page_size = 65536 if page_size == 1 else page_size
            pages = struct.unpack(">I", head[28:32])[0]
            size = file.stat().st_size
            if pages and size < pages * page_size:
                raise BagError(file, f"truncated: {size} bytes, the database header says {pages * page_size}")
        try:
            self.db = sqlite3.connect(f"file:{file}?mode=rw", uri=True, timeout=10, isolation_level=None)
        except sqlite3.OperationalError:
            # read-only media: no recovery possible, read what the file holds
            self.db = sqlite3.connect(f"file:{file}?immutable=1", uri=True, isolation_level=None)
        try:
            rows = self.db.execute("SELECT id, name, type, type_description_hash FROM topics ORDER BY id").fetchall()
        except sqlite3.DatabaseError as exc:
            self.db.close()
            raise BagError(file, f"not a readable rosbag2 database: {exc}") from None
        self.conns = [Conn(i, n, t, h or "") for i, n, t, h in rows]

    def counts(self) -> dict[int, int]:
        """Return messages per connection id."""
        out = {c.id: 0 for c in self.conns}
        try:
            for cid, n in self.db.execute("SELECT topic_id, count(*) FROM messages GROUP BY topic_id"):
                out[cid] = n
        except sqlite3.DatabaseError as exc:
            raise BagError(self.file, f"corrupt database: {exc}") from None
        return out

    def messages(self, ids, start=None, stop=None):
        """Yield (connection id, t_ns, data) of connections `ids` in time order (write order on ties)."""
        ids = list(ids)
        if not ids:
            return
        # only '?' placeholders are formatted in; the ids are bound as parameters
        query = f"SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({','.join('?' * len(ids))})"  # noqa: S608
        args: list = list(ids)
        if start is not None:
            query += " AND timestamp >= ?"
            args.append(start)
        if stop is not None:
            query += " AND timestamp < ?"
            args.append(stop)
        query += " ORDER BY timestamp, id"
        try:
            for cid, t, data in self.db.execute(query, args):
                yield cid, t, zstd.decompress(data) if self.zstd else bytes(data)
        except (sqlite3.DatabaseError, zstd.ZstdError) as exc:
            raise BagError(self.file, f"corrupt database: {exc}") from None

    def verify(self) -> None:
        """Read every message once (SQLite checks its pages as it reads them).

        Raises:
            BagError: naming the file and what SQLite found.
        """
        for _ in self.messages([c.id for c in self.conns]):
            pass

    def close(self) -> None:
        self.db.close()
