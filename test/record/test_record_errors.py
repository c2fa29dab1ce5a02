"""Bad bags are refused with a BagError that names the path and the problem."""

import os
import shutil

import pytest
from bagdata import chatter_bag
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from npc_ga.record import BagError, BagReader, repair_bag


def refused(path, match):
    with pytest.raises(BagError, match=match) as info:
        BagReader(path)
    assert str(path).split("/")[-1] in str(info.value)
    return str(info.value)


def test_missing(tmp_path):
    refused(tmp_path / "nothing", "does not exist")
    with pytest.raises(BagError, match="does not exist"):
        repair_bag(tmp_path / "nothing")


def test_not_a_bag(tmp_path):
    (tmp_path / "empty").mkdir()
    refused(tmp_path / "empty", "not a bag")
    (tmp_path / "notes.txt").write_text("hello")
    refused(tmp_path / "notes.txt", "not a bag")
    (tmp_path / "fake").mkdir()
    (tmp_path / "fake" / "fake.mcap").write_bytes(b"hello world, this is not mcap")
    refused(tmp_path / "fake", "not a readable MCAP")
    (tmp_path / "fake2").mkdir()
    (tmp_path / "fake2" / "metadata.yaml").write_text("{{{ not yaml")
    refused(tmp_path / "fake2", "metadata")


def test_metadata_lists_a_missing_file(small_bag):
    path, _ = small_bag
    for f in path.iterdir():
        if f.suffix in (".mcap", ".db3"):
            f.unlink()
    refused(path, "missing")


def test_truncated(small_bag):
    path, _ = small_bag
    file = next(f for f in path.iterdir() if f.suffix in (".mcap", ".db3"))
    os.truncate(file, file.stat().st_size // 2)
    refused(path, "truncated")


def test_corrupted(small_bag):
    path, _ = small_bag
    file = next(f for f in path.iterdir() if f.suffix in (".mcap", ".db3"))
    data = bytearray(file.read_bytes())
    mid = len(data) // 3
    data[mid : mid + 4096] = os.urandom(4096)
    file.write_bytes(bytes(data))
    with pytest.raises(BagError) as info:
        with BagReader(path) as r:  # structure damage shows at open, payload damage on reading
            list(r.messages())
            for g in r.complete_generations():
                r.generation(g)
            raise AssertionError("corruption went unnoticed")
    assert path.name in str(info.value)


def test_flipped_bytes_in_a_chunk_name_the_corrupt_chunk(tmp_path):
    """MCAP chunks carry a CRC-32: a few flipped payload bytes are caught, and the chunk named."""
    from bagdata import write_run

    from npc_ga.record import BagWriter, mcap_io

    path = tmp_path / "bag"
    with BagWriter(path) as w:
        write_run(w, 4, population=3, genes=30)
    file = next(path.glob("*.mcap"))
    with open(file, "rb") as bio:
        scan = mcap_io.scan(bio)
    assert all(c.crc != 0 for c in scan.chunks)
    with BagReader(path) as r:
        assert [r.generation(g).generation for g in r.complete_generations()] == [0, 1, 2, 3]
        window = r._window[2]
    # flip bytes in the middle of a genome of generation 2: inside its chunk's payload
    target = next(c for c in scan.chunks if c.start_time >= window[0] and c.index and len(c.index) > 1)
    data = bytearray(file.read_bytes())
    middle = target.data_offset + target.compressed_size // 2
    data[middle : middle + 200] = bytes(b ^ 0xFF for b in data[middle : middle + 200])
    file.write_bytes(bytes(data))
    # caught at open, whichever generation a command would read: none reads a changed bag as whole
    refused(path, f"corrupt chunk: chunk at byte {target.offset} fails its CRC-32")


def test_head_destroyed(small_bag):
    path, _ = small_bag
    file = next(f for f in path.iterdir() if f.suffix in (".mcap", ".db3"))
    with open(file, "r+b") as f:
        f.write(b"\0" * 64)
    refused(path, "not a")


@pytest.mark.parametrize("plugin", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_foreign(tmp_path, plugin):
    msg = refused(chatter_bag(tmp_path / "chatter", plugin), "foreign")
    assert "/chatter" in msg


@pytest.mark.parametrize("plugin", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_repair_refuses_another_programs_bag_and_changes_nothing(tmp_path, plugin):
    chatter_bag(tmp_path / "chatter", plugin)
    before = {p.name: p.read_bytes() for p in (tmp_path / "chatter").iterdir()}
    with pytest.raises(BagError, match=r"not an npc_ga bag \(its topics are \['/chatter'\]"):
        repair_bag(tmp_path / "chatter")
    assert {p.name: p.read_bytes() for p in (tmp_path / "chatter").iterdir()} == before


@pytest.mark.parametrize(
    "text, problem",
    [
        ("", "holds no 'rosbag2_bagfile_information' mapping (it is empty)"),
        ("- a list\n", "holds no 'rosbag2_bagfile_information' mapping"),
        ("rosbag2_bagfile_information:\n  version: 9\n", "has no 'storage_identifier'"),
        ("rosbag2_bagfile_information: {version: [unclosed\n", "not valid YAML"),
        ("rosbag2_bagfile_information:\n  version: nine\n  storage_identifier: mcap\n", "wrong type"),
    ],
)
def test_a_broken_metadata_file_is_named_in_one_line(small_bag, text, problem):
    path, _ = small_bag
    (path / "metadata.yaml").write_text(text)
    message = refused(path, "metadata.yaml")
    assert problem in message and "\n" not in message


def test_a_changed_definition_of_an_optional_topic_leaves_the_bag_readable(small_bag, tmp_path):
    """Heartbeats (/npc_ga/workers) are no reader's concern: a bag from before their message grew still reads."""
    import yaml

    from npc_ga.record import BagReader

    path, _ = small_bag
    older = tmp_path / "older"
    shutil.copytree(path, older)
    meta = yaml.safe_load((older / "metadata.yaml").read_text())
    for t in meta["rosbag2_bagfile_information"]["topics_with_message_count"]:
        if t["topic_metadata"]["name"] == "/npc_ga/workers":
            t["topic_metadata"]["type_description_hash"] = "RIHS01_" + "0" * 64
    (older / "metadata.yaml").write_text(yaml.safe_dump(meta))
    if older.joinpath("bag.db3").exists():
        import sqlite3

        db = sqlite3.connect(older / "bag.db3")
        db.execute("UPDATE topics SET type_description_hash = 'RIHS01_00' WHERE name = '/npc_ga/workers'")
        db.commit()
        db.close()
    assert "/npc_ga/workers" in BagReader(path).conns
    reader = BagReader(older)
    assert "/npc_ga/workers" not in reader.conns
    assert reader.summaries() == BagReader(path).summaries()


def test_incompatible_type_on_our_topic(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(tmp_path / "other", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection("/npc_ga/genomes", "std_msgs/msg/String", typestore=store)
    refused(tmp_path / "other", "incompatible.*std_msgs/msg/String")


def test_incompatible_versions(small_bag, tmp_path):
    path, _ = small_bag
    meta = path / "metadata.yaml"
    text = meta.read_text()
    newer = tmp_path / "newer"
    shutil.copytree(path, newer)
    (newer / "metadata.yaml").write_text(text.replace('format_version: "1"', 'format_version: "99"'))
    refused(newer, "incompatible: npc_ga bag format 99")
    v10 = tmp_path / "v10"
    shutil.copytree(path, v10)
    (v10 / "metadata.yaml").write_text(text.replace("  version: 9", "  version: 10", 1))
    refused(v10, "incompatible: rosbag2 metadata version 10")
    changed = tmp_path / "changed"
    shutil.copytree(path, changed)
    (changed / "metadata.yaml").write_text(text.replace("RIHS01_", "RIHS01_0", 1))
    if path.joinpath("bag.db3").exists():  # sqlite keeps the hash in the database too
        import sqlite3

        db = sqlite3.connect(changed / "bag.db3")
        db.execute("UPDATE topics SET type_description_hash = 'RIHS01_00' WHERE name = '/npc_ga/run'")
        db.commit()
        db.close()
    refused(changed, "incompatible.*type hash")


@pytest.mark.parametrize(
    ("old", "new", "problem"),
    [
        ('format_version: "1"', 'format_version: "999"', "incompatible: npc_ga bag format 999"),
        ("  version: 9", "  version: 99", "incompatible: rosbag2 metadata version 99"),
    ],
)
def test_repair_refuses_a_newer_format_and_changes_nothing(small_bag, tmp_path, old, new, problem):
    path, _ = small_bag
    newer = tmp_path / "newer"
    shutil.copytree(path, newer)
    meta = newer / "metadata.yaml"
    meta.write_text(meta.read_text().replace(old, new, 1))
    before = {p.name: p.read_bytes() for p in newer.iterdir()}
    with pytest.raises(BagError, match=problem):
        repair_bag(newer)
    assert {p.name: p.read_bytes() for p in newer.iterdir()} == before
    refused(newer, problem)
