"""repair_bag: make a bag left by a killed writer readable by every rosbag2 reader."""

from __future__ import annotations

import sqlite3
from pathlib import Path

from npc_ga.record import mcap_io
from npc_ga.record import metadata as bagmeta
from npc_ga.record.errors import BagError, IncompatibleBag
from npc_ga.record.msgtypes import get_npc_typestore
from npc_ga.record.reader import find_storage
from npc_ga.record.storage import SQLITE_MAGIC
from npc_ga.record.topics import TOPIC_GENERATIONS, TOPICS

ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"


def _digest(msgtype: str, stored: str) -> str:
    if stored:
        return stored
    try:
        return get_npc_typestore().hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - a foreign type: no hash known
        return ""


def _locate(path: Path) -> tuple[Path, Path, dict | None]:
    try:
        file, info = find_storage(path)
    except IncompatibleBag:
        raise  # a format this npc_ga does not know: rewriting it would lose what it does not understand
    except BagError:
        if not path.is_dir():
            raise
        found = sorted(list(path.glob("*.mcap")) + list(path.glob("*.db3")))
        if len(found) != 1:
            raise BagError(path, f"cannot repair: {len(found)} .mcap/.db3 files (expected 1)") from None
        file, info = found[0], None  # metadata.yaml unreadable: rebuilt from the storage
    return (file.parent if path.is_dir() else path.parent), file, info


def repair_bag(path) -> str:
    """Rebuild the storage index and metadata.yaml of the bag at `path`; return what was done.

    MCAP: keeps every complete chunk up to the last that holds a generation
    summary (everything, if none does), drops the torn or unfinished tail and
    writes the summary section and footer. SQLite: lets SQLite recover its WAL
    or journal (the unfinished generation's transaction is rolled back) and
    turns the database into a plain rollback-journal file. Both: metadata.yaml
    is written anew from what the storage holds. Idempotent.

    Raises:
        BagError: nothing at `path` that could be a bag, or its head is damaged.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(path, "does not exist")
    bag_dir, file, old = _locate(path)
    old_custom = dict((old or {}).get("custom_data") or {})
    done: list[str] = []
    if file.suffix == ".mcap":
        topics, start, end = _repair_mcap(file, done, old_custom)
        mode = fmt = ""
    else:
        topics, start, end, compressed = _repair_sqlite(file, done)
        mode = fmt = ""
        if compressed:
            mode, fmt = "message", "zstd"
    info = _info(file, topics, start, end, mode, fmt, old_custom)
    summaries = info["custom_data"]["generations"]
    if old is None:
        done.append("metadata.yaml was missing or unreadable: rebuilt")
    bagmeta.write(bag_dir, info, fsync=True)
    done.append(f"metadata.yaml written: {info['message_count']} messages, {summaries} generation summaries")
    return "; ".join(done)


def _info(file, topics, start, end, mode, fmt, old_custom, size=None) -> dict:
    custom = {k: v for k, v in old_custom.items() if k not in ("format", "format_version", "npc_ga_version")}
    custom["closed"] = "true"
    if file.suffix == ".mcap":
        custom["committed_bytes"] = size if size is not None else file.stat().st_size
    custom["generations"] = next(
        (t["message_count"] for t in topics if t["topic_metadata"]["name"] == TOPIC_GENERATIONS), 0
    )
    return bagmeta.build(
        storage="mcap" if file.suffix == ".mcap" else "sqlite3",
        filename=file.name,
        topics=topics,
        start=start,
        end=end,
        compression_mode=mode,
        compression_format=fmt,
        custom=custom,
    )


def _refuse_foreign(file: Path, topics) -> None:
    """Raise BagError, before anything is written, if the storage holds topics and none is npc_ga's."""
    topics = sorted(set(topics))
    if topics and not any(t in TOPICS for t in topics):
        raise BagError(
            file,
            f"cannot repair: not an npc_ga bag (its topics are {topics}; npc_ga's are {sorted(TOPICS)}); "
            "nothing was changed",
        )


def _repair_mcap(file: Path, done: list[str], old_custom: dict):
    with open(file, "r+b") as bio:
        try:
            sc = mcap_io.scan(bio)
            mcap_io.complete_definitions(bio, sc)
            # a chunk whose bytes changed is not a torn tail: keeping it, or cutting there, would hide it
            mcap_io.check_chunks(bio, sc.chunks)
        except mcap_io.McapFormatError as exc:
            raise BagError(file, f"cannot repair: {exc}") from None
        _refuse_foreign(file, (ch[1] for ch in sc.channels.values()))
        summary_ids = {cid for cid, ch in sc.channels.items() if ch[1] == TOPIC_GENERATIONS}
        clean = sc.data_end_found and sc.footer_ok
        keep = sc.chunks
        if not clean:
            last = max((i for i, c in enumerate(sc.chunks) if summary_ids & set(c.index or {})), default=None)
            keep = sc.chunks if last is None else sc.chunks[: last + 1]
        counts: dict[int, int] = {}
        for c in keep:
            for cid, entries in (c.index or {}).items():
                counts[cid] = counts.get(cid, 0) + len(entries)
        topics = []
        for cid, (sid, topic, _, _) in sorted(sc.channels.items()):
            msgtype = sc.schemas.get(sid, ("",))[0]
            topics.append(bagmeta.topic_entry(topic, msgtype, _digest(msgtype, ""), counts.get(cid, 0)))
        times = [(c.start_time, c.end_time) for c in keep if c.index]
        start = min((t[0] for t in times), default=0)
        end = max((t[1] for t in times), default=0)
        if clean:
            done.append("MCAP file was complete: left as it is")
        else:
            dropped = sc.chunks[len(keep) :]
            lost = sum(len(v) for c in dropped for v in (c.index or {}).values())
            cut = keep[-1].index_end if keep else sc.data_start
            text = bagmeta.dump_yaml(_info(file, topics, start, end, "", "", old_custom, size=0))
            mcap_io.close_file(bio, sc, keep, text)
            why = sc.problem or "its footer is missing or damaged"
            done.append(
                f"MCAP file had no summary ({why}): kept {len(keep)} chunks, cut the file from "
                f"{sc.size} to {cut} bytes (dropping {len(dropped)} chunks = {lost} messages of an unfinished "
                "generation, and any torn record); wrote the last message index, the summary and the footer"
            )
    return topics, start, end


def _repair_sqlite(file: Path, done: list[str]):
    with open(file, "rb") as f:
        if not f.read(16).startswith(SQLITE_MAGIC):
            raise BagError(file, "cannot repair: not an SQLite 3 database")
    try:
        # read-only and ignoring any WAL: what a finished writer left in the file itself
        ro = sqlite3.connect(f"file:{file}?immutable=1", uri=True)
        try:
            names = [r[0] for r in ro.execute("SELECT name FROM topics")]
        finally:
            ro.close()
    except sqlite3.DatabaseError:
        names = []  # no topics table yet (all in the WAL): nothing to judge by
    _refuse_foreign(file, names)
    had_wal = Path(f"{file}-wal").exists()
    had_journal = Path(f"{file}-journal").exists()
    db = sqlite3.connect(str(file), isolation_level=None, timeout=10)
    try:
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        db.execute("PRAGMA journal_mode=DELETE")
        check = db.execute("PRAGMA quick_check").fetchone()[0]
        if check != "ok":
            raise BagError(file, f"cannot repair: SQLite quick_check says {check}")
        rows = db.execute(
            "SELECT topics.id, name, type, type_description_hash, count(messages.id) FROM topics "
            "LEFT JOIN messages ON topics.id = messages.topic_id GROUP BY topics.id ORDER BY topics.id"
        ).fetchall()
        start, end = db.execute("SELECT min(timestamp), max(timestamp) FROM messages").fetchone()
        first = db.execute("SELECT data FROM messages LIMIT 1").fetchone()
        compressed = bool(first and bytes(first[0][:4]) == ZSTD_MAGIC)
        topics = [bagmeta.topic_entry(n, t, _digest(t, h or ""), c) for _, n, t, h, c in rows]
        if not db.execute("SELECT count(*) FROM metadata").fetchone()[0]:
            text = bagmeta.dump_yaml({"message_count": sum(r[4] for r in rows)})
            db.execute("INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)", (bagmeta.ROSBAG2_VERSION, text))
    except sqlite3.DatabaseError as exc:
        raise BagError(file, f"cannot repair: {exc}") from None
    finally:
        db.close()
    if had_wal or had_journal:
        done.append(
            "SQLite recovered its " + ("WAL" if had_wal else "journal") + " (an unfinished generation is rolled back)"
        )
    else:
        done.append("SQLite database was consistent")
    return topics, start or 0, end or 0, compressed
