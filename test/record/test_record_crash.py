"""SIGKILL a writing process at random moments; every generation it finished must survive."""

import os
import random
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bagdata import generation_messages
from rosbags.rosbag2 import Reader

from npc_ga.record import BagReader, repair_bag
from npc_ga.record.topics import TOPIC_GENERATIONS, TOPIC_GENOMES

HERE = Path(__file__).parent
POPULATION, GENES = 40, 190  # genomes of ~28 KB, as in the paper's setup


def run_and_kill(path: Path, storage: str, delay: float) -> int:
    """Start the writer, kill it `delay` s after its first generation; return the last generation it ended."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, str(HERE / "crash_writer.py"), str(path), storage, str(POPULATION), str(GENES)],
        stdout=subprocess.PIPE,
        env=env,
    )
    ended = -1
    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        fd = proc.stdout.fileno()
        buf = b""
        deadline = None
        while True:
            timeout = 20.0 if deadline is None else max(0.0, deadline - time.monotonic())
            if not sel.select(timeout):
                break
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            buf += chunk
            *lines, buf = buf.split(b"\n")
            for line in lines:
                if line.startswith(b"ended "):
                    ended = int(line.split()[1])
                    if deadline is None:
                        deadline = time.monotonic() + delay
            if deadline is not None and time.monotonic() >= deadline:
                break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        # lines already printed before the kill count as ended too
        rest = buf + proc.stdout.read()
        proc.stdout.close()
        for line in rest.split(b"\n"):
            if line.startswith(b"ended "):
                ended = int(line.split()[1])
    return ended


def check_generations(reader, upto):
    gens = reader.complete_generations()
    assert gens[: upto + 1] == list(range(upto + 1)), (gens, upto)
    for g in (0, upto):
        gen = reader.generation(g)
        want = [f for t, f, _ in generation_messages(g, POPULATION, GENES) if t == TOPIC_GENOMES]
        assert len(gen.genomes) == POPULATION and len(gen.evaluations) == POPULATION
        assert (gen.genomes[-1]["forces"] == want[-1]["forces"]).all()
    return gens


@pytest.mark.parametrize("trial", range(5))
def test_sigkill_keeps_finished_generations(tmp_path, storage, trial):
    rnd = random.Random(f"{storage}-{trial}")
    path = tmp_path / "bag"
    ended = run_and_kill(path, storage, rnd.uniform(0.0, 0.25))
    assert ended >= 0
    with BagReader(path) as r:  # readable as the kill left it
        before = check_generations(r, ended)
        assert r.needs_repair
    report = repair_bag(path)
    assert "metadata.yaml written" in report
    with BagReader(path) as r:
        after = check_generations(r, ended)
        assert not r.needs_repair
        total = sum(r.counts.values())
    assert after == before  # repair keeps every complete generation it could read
    with Reader(path) as rr:  # and rosbags' own reader accepts the repaired bag
        assert rr.message_count == total
        seen = sum(1 for c, _, _ in rr.messages() if c.topic == TOPIC_GENERATIONS)
        assert seen == len(after)
    assert "left as it is" in repair_bag(path) or "consistent" in repair_bag(path)  # idempotent


def test_torn_mcap_tail_at_every_kind_of_offset(tmp_path):
    """A write torn at any byte after the last end_generation loses only the unfinished generation."""
    import shutil

    from bagdata import TYPES, write_run

    from npc_ga.record import BagWriter
    from npc_ga.record.msgtypes import encode

    src = tmp_path / "src"
    w = BagWriter(src, storage="mcap")
    write_run(w, 3, population=10, genes=190)
    committed = (src / "src.mcap").stat().st_size
    for topic, fields, t in generation_messages(3, 10, 190)[:-1]:  # > 1 MiB: chunks, but no summary
        w.write(topic, encode(fields, TYPES[topic]), t)
    w._store.close_chunk()
    w._store.bio.flush()
    size = (src / "src.mcap").stat().st_size
    assert size > committed
    rnd = random.Random(5)
    for n, cut in enumerate(
        [committed, committed + 1, committed + 9, size - 1] + [rnd.randrange(committed, size) for _ in range(6)]
    ):
        bag = tmp_path / f"b{n}"
        shutil.copytree(src, bag)
        os.truncate(bag / "src.mcap", cut)
        with BagReader(bag) as r:
            assert r.complete_generations()[:3] == [0, 1, 2]
        repair_bag(bag)
        with BagReader(bag) as r:
            assert r.complete_generations() == [0, 1, 2]
            assert len(r.generation(2).genomes) == 10
        with Reader(bag) as rr:
            assert sum(1 for _ in rr.messages()) == rr.message_count == 1 + 3 * 21  # torn generation dropped
