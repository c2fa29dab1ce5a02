"""Round trips through BagWriter / BagReader / rosbags' Reader, and the CDR of rosbags vs rclpy."""

import struct
import zlib

import numpy as np
import pytest
from bagdata import TYPES, generation_messages, run_description, write_run
from rosbags.rosbag2 import Reader

from npc_ga.record import BagError, BagReader, BagWriter
from npc_ga.record.msgtypes import encode
from npc_ga.record.topics import TOPIC_GENERATIONS, TOPIC_GENOMES, TOPIC_RUN, TOPICS


@pytest.mark.parametrize("compression", [None, "zstd"])
def test_everything_written_reads_back_identical(tmp_path, storage, compression):
    path = tmp_path / "bag"
    with BagWriter(path, storage=storage, compression=compression) as w:
        written = write_run(w, 4)
    with BagReader(path) as r:
        got = [(topic, data, t) for topic, _, t, data in r.messages()]
        assert got == written
        assert r.complete_generations() == [0, 1, 2, 3]
        assert not r.needs_repair
        assert r.run_description() == run_description()
        for g in range(4):
            expected = generation_messages(g, 4, 20)
            gen = r.generation(g)
            want_genomes = [f for t, f, _ in expected if t == TOPIC_GENOMES]
            assert [x["individual"] for x in gen.genomes] == [0, 1, 2, 3]
            for have, want in zip(gen.genomes, want_genomes):
                assert have["forces"].dtype == np.float32
                assert have["forces"].shape == (want["gene_count"], 36)
                np.testing.assert_array_equal(have["forces"], want["forces"])
                assert have["parents"] == list(want["parents"])
                assert {k: have[k] for k in ("run_id", "generation", "growth_seed", "origin")} == {
                    k: want[k] for k in ("run_id", "generation", "growth_seed", "origin")
                }
            want_evals = [f for t, f, _ in expected if t == "/npc_ga/evaluations"]
            assert gen.evaluations == want_evals
            assert gen.summary == [f for t, f, _ in expected if t == TOPIC_GENERATIONS][0]
        assert r.summaries() == [r.generation(g).summary for g in range(4)]
    # rosbags' own reader reads the finished bag without help
    with Reader(path) as rr:
        assert rr.message_count == len(written)
        assert sorted((c.topic, t, bytes(d)) for c, t, d in rr.messages()) == sorted((a, c, b) for a, b, c in written)
        assert {c.topic for c in rr.connections} == set(TOPICS)
        assert all(c.ext.offered_qos_profiles for c in rr.connections)


def test_unfinished_generation_is_not_complete(tmp_path, storage):
    path = tmp_path / "bag"
    with BagWriter(path, storage=storage) as w:
        write_run(w, 2)
        for topic, fields, t in generation_messages(2, 4, 20):
            if topic != TOPIC_GENERATIONS:
                w.write(topic, encode(fields, TYPES[topic]), t)
    with BagReader(path) as r:
        assert r.complete_generations() == [0, 1]
        with pytest.raises(BagError, match="generation 2 is not complete"):
            r.generation(2)


def test_writer_refuses_existing_path_and_bad_input(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path / "exists")
    with pytest.raises(BagError, match="storage='rosbag1'"):
        BagWriter(tmp_path / "a", storage="rosbag1")
    with BagWriter(tmp_path / "b") as w:
        with pytest.raises(BagError, match="/chatter"):
            w.write("/chatter", b"", 1)
        with pytest.raises(BagError, match="t_ns"):
            w.write(TOPIC_RUN, b"", -1)


def test_same_timestamps_keep_write_order(tmp_path, storage):
    """The coordinator stamps a whole generation with one time: order must survive."""
    path = tmp_path / "bag"
    with BagWriter(path, storage=storage) as w:
        msgs = [(t, encode(f, TYPES[t])) for t, f, _ in generation_messages(0, 6, 20)]
        for topic, data in msgs:
            w.write(topic, data, 42)
        w.end_generation()
    with BagReader(path) as r:
        assert [(t, d) for t, _, _, d in r.messages()] == msgs
        assert len(r.generation(0).genomes) == 6


def test_rosbags_cdr_equals_rclpy_serialization():
    """Same bytes both ways, except alignment padding: rclpy (Fast CDR) leaves it uninitialized."""
    from rclpy.serialization import deserialize_message, serialize_message

    from npc_ga.record.msgtypes import decode, get_npc_typestore
    from npc_ga_msgs.msg import Evaluation, GenerationSummary, Genome, RunDescription

    store = get_npc_typestore()
    fields = {t: f for t, f, _ in generation_messages(3, 2, 5)}
    cases = [(RunDescription, run_description(), TOPIC_RUN)] + [
        (cls, fields[topic], topic)
        for cls, topic in (
            (Genome, TOPIC_GENOMES),
            (Evaluation, "/npc_ga/evaluations"),
            (GenerationSummary, TOPIC_GENERATIONS),
        )
    ]
    for cls, f, topic in cases:
        ours = encode(f, TYPES[topic])
        msg = deserialize_message(ours, cls)  # rclpy reads what rosbags wrote
        theirs = serialize_message(msg)
        assert len(theirs) == len(ours)
        assert encode(decode(theirs, TYPES[topic]), TYPES[topic]) == ours  # rosbags reads rclpy's bytes
        differ = [i for i in range(len(ours)) if ours[i] != theirs[i]]
        assert all(ours[i] == 0 for i in differ)  # only zero padding of ours can differ
        assert len(differ) <= 3 * len(store.fielddefs[TYPES[topic]][1])
        if topic == TOPIC_GENOMES:
            np.testing.assert_array_equal(np.asarray(msg.forces, np.float32), f["forces"].ravel())


def test_custom_data_counts_the_generation_summaries(tmp_path, storage):
    """The run description is committed on its own, as the coordinator does; it is no generation."""
    import yaml

    from npc_ga.record import repair_bag

    path = tmp_path / "bag"

    def recorded():
        return int(
            yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"][
                "generations"
            ]
        )

    def summaries():
        info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        (entry,) = [t for t in info["topics_with_message_count"] if t["topic_metadata"]["name"] == TOPIC_GENERATIONS]
        return entry["message_count"]

    with BagWriter(path, storage=storage) as w:
        w.write(TOPIC_RUN, encode(run_description(), TYPES[TOPIC_RUN]), 1)
        w.end_generation()
        assert recorded() == summaries() == 0
        write_run(w, 3, start=1)
        assert recorded() == summaries() == 3  # the topics' metadata is rendered once, their counts every time
    assert recorded() == summaries() == 3
    repair_bag(path)
    assert recorded() == 3


@pytest.mark.parametrize("compression", [None, "zstd"])
def test_fast_mcap_messages_are_rosbags_own_records_to_the_byte(tmp_path, compression):
    """BagWriter appends MCAP Message records itself: the file is the one rosbags' write makes,
    chunk closes past 1 MiB included (200-gene genomes of 36 values: 28.8 KB each)."""
    bags = []
    for fast in (True, False):
        path = tmp_path / f"fast_{fast}" / "bag"  # the same name: the file records it
        path.parent.mkdir()
        with BagWriter(path, "mcap", compression) as writer:
            writer._fast_mcap = fast
            write_run(writer, generations=3, population=30, genes=200)
            chunks = len(writer._store.chunks)
        bags.append(next(path.glob("*.mcap")).read_bytes())
    assert chunks > 3 + 2  # past the size limit, not only the generations' own closes
    assert bags[0] == bags[1]


def rosbags_close_with_crc(store) -> None:
    """Close the chunk as rosbags does, then write its CRC-32 into the field rosbags leaves 0."""
    from rosbags.rosbag2.storage_mcap import McapWriter

    crc = zlib.crc32(store.chunk.bio.getbuffer())
    start = store.bio.tell()
    McapWriter.close_chunk(store)
    end = store.bio.tell()
    store.bio.seek(start + 1 + 8 + 3 * 8)  # opcode, length, start and end time, uncompressed size
    store.bio.write(struct.pack("<I", crc))
    store.bio.seek(end)


@pytest.mark.parametrize("compression", [None, "zstd"])
def test_chunks_are_closed_as_rosbags_closes_them_with_their_crc(tmp_path, monkeypatch, compression):
    """BagWriter closes MCAP chunks itself: the file is the one rosbags' close_chunk makes, with
    each chunk's CRC filled in, chunk closes past 1 MiB, message indexes and the summary included."""
    import npc_ga.record.writer as writer_module

    bags = []
    for ours in (True, False):
        if not ours:
            monkeypatch.setattr(writer_module, "_close_chunk", rosbags_close_with_crc)
        path = tmp_path / f"ours_{ours}" / "bag"  # the same name: the file records it
        path.parent.mkdir()
        with BagWriter(path, "mcap", compression) as writer:
            write_run(writer, generations=3, population=30, genes=200)
            chunks = len(writer._store.chunks)
        bags.append(next(path.glob("*.mcap")).read_bytes())
    assert chunks > 3 + 2
    assert bags[0] == bags[1]


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_write_many_appends_what_as_many_writes_do_to_the_byte(tmp_path, storage):
    """A generation's genomes and evaluations, stamped alike as the coordinator stamps them,
    through write_many or one write each; past the chunk size (200-gene genomes) in MCAP."""
    bags = []
    for many in (True, False):
        path = tmp_path / f"many_{many}" / "bag"  # the same name: the file records it
        path.parent.mkdir()
        with BagWriter(path, storage) as writer:
            writer.write(TOPIC_RUN, encode(run_description(), TYPES[TOPIC_RUN]), 1)
            for g in range(3):
                messages = [(topic, encode(f, TYPES[topic])) for topic, f, _ in generation_messages(g, 30, 200)]
                t = 10 + g
                records, (summary_topic, summary) = messages[:-1], messages[-1]
                if many:
                    writer.write_many(records, t)
                else:
                    for topic, data in records:
                        writer.write(topic, data, t)
                writer.write(summary_topic, summary, t)
                writer.end_generation()
        bags.append(sorted(f.read_bytes() for f in path.iterdir() if f.suffix in (".mcap", ".db3", ".yaml")))
    assert bags[0] == bags[1]
    with pytest.raises(BagError, match="not an npc_ga topic"):
        with BagWriter(tmp_path / "other", storage) as writer:
            writer.write_many([(TOPIC_GENOMES, b""), ("/chatter", b"")], 1)


@pytest.mark.parametrize("storage, compression", [("mcap", None), ("mcap", "zstd"), ("sqlite3", None)])
def test_write_block_appends_what_write_many_does_to_the_byte(tmp_path, storage, compression):
    """A block of records of one topic, of unequal sizes, after records already in the chunk and
    past the chunk size more than once (about 3.5 MB of genomes), as write_many appends them."""
    rng = np.random.default_rng(4)
    sizes = rng.integers(0, 9000, 800)
    sizes[:3] = (0, 1, 2 * 2**20)  # an empty record, one byte, one past the chunk size on its own
    data = rng.integers(0, 256, int(sizes.sum()), dtype=np.uint8).tobytes()
    ends = np.cumsum(sizes).tolist()
    records = [(TOPIC_GENOMES, data[a:b]) for a, b in zip([0] + ends[:-1], ends)]
    bags = []
    for block in (True, False):
        path = tmp_path / f"block_{block}" / "bag"  # the same name: the file records it
        path.parent.mkdir()
        with BagWriter(path, storage, compression) as writer:
            writer.write(TOPIC_RUN, encode(run_description(), TYPES[TOPIC_RUN]), 1)
            for t in (5, 6):  # the second block starts in a chunk the first left open
                if block:
                    writer.write_block(TOPIC_GENOMES, data, sizes, t)
                else:
                    writer.write_many(records, t)
            writer.end_generation()
        bags.append(sorted(f.read_bytes() for f in path.iterdir() if f.suffix in (".mcap", ".db3", ".yaml")))
    assert bags[0] == bags[1]
    with pytest.raises(BagError, match="sizes that add up to 3, not 2 bytes"):
        with BagWriter(tmp_path / "other", storage) as writer:
            writer.write_block(TOPIC_GENOMES, b"ab", [1, 2], 1)


def test_rendered_topic_metadata_dumps_as_plain_mappings():
    import json

    from npc_ga.record import metadata

    entries = [
        metadata.topic_entry(name, spec.msgtype, "RIHS01_" + "ab" * 32, k)
        for k, (name, spec) in enumerate(TOPICS.items())
    ]
    info = {"version": 9, "topics_with_message_count": entries, "custom_data": {"generations": "3"}}
    plain = json.loads(json.dumps(info))  # the same content in plain dicts and lists
    for _ in range(2):  # rendered, then from the cache
        assert metadata.dump_yaml(info) == metadata.dump_yaml(plain)
        assert metadata.dump_yaml({"outer": [info]}) == metadata.dump_yaml({"outer": [plain]})
