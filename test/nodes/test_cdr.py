"""The coordinator's hand-written CDR is rclpy's, to the byte, for every shape of message it sends.

rclpy leaves alignment padding uninitialized (whatever its buffer held), where
the hand-written CDR writes zeros: a byte may differ only where ours is padding.
"""

import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from npc_ga.errors import ConfigError
from npc_ga.ga.engine import Candidate
from npc_ga.nodes import cdr
from npc_ga.nodes.messages import evaluation_fields, evaluation_msg, genome_msg
from npc_ga.sim.result import EndReason, EpisodeResult
from npc_ga_msgs.msg import Evaluation, GenomeBatch, GenomeRef


def assert_same_cdr(ours: bytes, msg) -> None:
    """Assert `ours` is serialize_message(msg) but for padding, and reads back as `msg`."""
    ref = serialize_message(msg)
    assert len(ours) == len(ref)
    differ = [i for i, (a, b) in enumerate(zip(ours, ref)) if a != b]
    assert all(ours[i] == 0 for i in differ), f"bytes {differ[:8]} differ and are not padding"
    assert len(differ) <= 7 * (len(ours) // 64 + 4)  # padding only: a few bytes per field, not whole values
    assert deserialize_message(ours, type(msg)) == msg


def candidates(rng, count=12):
    """Return candidates of every shape: force tapes of any length (int8 and float32 codes),
    controller genomes, no, one or two parents, run ids and names of any length."""
    out = []
    for i in range(count):
        if i % 3 == 2:
            genome = rng.uniform(0, 1, (23, 1)).astype(np.float32)
        else:
            dtype = np.int8 if i % 2 else np.float32
            genome = rng.integers(-100, 101, (int(rng.integers(1, 60)), 36)).astype(dtype)
        parents = tuple(int(p) for p in rng.integers(0, 1000, int(rng.integers(0, 3))))
        seed = int(rng.integers(0, 2**63)) * 2 + int(rng.integers(2))
        out.append(Candidate(int(rng.integers(0, 2**20)), i, genome, parents, "base+reset"[: i + 1], seed))
    return out


def test_genome_is_serialize_message_of_genome_msg(rng):
    for c in candidates(rng):
        for run_id, worker in (("147d0209a6aa", "w1"), ("r", "worker_with_a_long_name_7"), ("", "w")):
            assert_same_cdr(
                cdr.genome(run_id, c.generation, c, worker, 3), genome_msg(run_id, c.generation, c, worker, 3)
            )


@pytest.mark.parametrize("episodes", [False, True])
def test_genome_batch_is_serialize_message_of_the_batch(rng, episodes):
    for size in (0, 1, 2, 5):
        cs = candidates(rng, size)
        sends = [(c, f"w{k % 3}", k) for k, c in enumerate(cs)]
        eps = [k % 4 for k in range(size)] if episodes else []
        batch = GenomeBatch()
        batch.genomes = [genome_msg("run7", 11, c, w, a) for c, w, a in sends]
        batch.episodes = eps
        batch.nonce = 123456789012345
        assert_same_cdr(cdr.genome_batch("run7", 11, sends, eps, nonce=123456789012345), batch)


def test_revocation_batch_is_serialize_message_of_the_batch(rng):
    for run_id in ("147d0209a6aa", "r", "run_7", ""):
        for size in (1, 2, 7):
            refs = [tuple(int(x) for x in rng.integers(0, 2**31, 3)) for _ in range(size)]
            batch = GenomeBatch(nonce=int(rng.integers(0, 2**63)))
            batch.revoked = [
                GenomeRef(run_id=run_id, generation=9, individual=i, attempt=a, episode=e) for i, a, e in refs
            ]
            assert_same_cdr(cdr.revocation_batch(run_id, 9, refs, nonce=batch.nonce), batch)


def test_evaluation_is_serialize_message(rng):
    for k, reason in enumerate(EndReason):
        genome = genome_msg("a" * (k + 1), 4, candidates(rng, 1)[0], "w" + "x" * k, k)
        result = EpisodeResult(
            fitness=float(rng.normal()),
            distance=float(rng.uniform()),
            steps=k * 7,
            end_reason=reason,
            genes_appended=k,
            sim_time=0.02 * k,
            wall_time=1e-5 * k,
        )
        msg = evaluation_msg(genome, genome.worker, result)
        assert_same_cdr(cdr.evaluation(msg), msg)
    # every alignment the strings can leave, for the layouts cached by string lengths
    for run_len in range(10):
        for worker_len in range(10):
            msg = Evaluation(
                run_id="r" * run_len,
                generation=run_len,
                individual=worker_len,
                worker="w" * worker_len,
                attempt=3,
                fitness=float(rng.normal()),
                distance=-1.5,
                steps=run_len * worker_len,
                end_reason=EndReason.MAX_LENGTH.value if run_len % 2 else "",
                sim_time=0.5,
                wall_time=2e-3,
            )
            assert_same_cdr(cdr.evaluation(msg), msg)
    nan = Evaluation(run_id="r", worker="w", end_reason="fall", fitness=float("nan"))  # NaN != NaN: by field
    back = deserialize_message(cdr.evaluation(nan), Evaluation)
    assert np.isnan(back.fitness) and (back.run_id, back.worker, back.end_reason) == ("r", "w", "fall")
    assert len(cdr.evaluation(nan)) == len(serialize_message(nan))


def test_evaluation_batch_reads_what_rclpy_writes(rng):
    from npc_ga_msgs.msg import EvaluationBatch

    for count, episodes in ((0, False), (1, False), (4, False), (3, True)):
        batch = EvaluationBatch()
        for k in range(count):
            genome = genome_msg("r" * (k + 1), 9, candidates(rng, 1)[0], "w" + "q" * k, k)
            result = EpisodeResult(
                fitness=float(rng.normal()),
                distance=float(rng.normal()),
                steps=k,
                end_reason=list(EndReason)[k % 4],
                genes_appended=2 * k,
                sim_time=0.5 * k,
                wall_time=0.25 * k,
            )
            batch.evaluations.append(evaluation_msg(genome, genome.worker, result))
        batch.episodes = [k % 2 for k in range(count)] if episodes else []
        batch.nonce = 77
        evals, eps = cdr.evaluation_batch(serialize_message(batch))
        assert eps == list(batch.episodes)
        for got, msg in zip(evals, batch.evaluations, strict=True):
            assert got == tuple(getattr(msg, f) for f in cdr.EvaluationFields._fields)


@pytest.mark.parametrize("episodes", [False, True])
def test_evaluation_batch_bytes_is_serialize_message_of_the_batch(rng, episodes):
    from npc_ga_msgs.msg import EvaluationBatch

    # strings of every length mod 8 put each record at every alignment within the batch
    for count in (0, 1, 2, 3, 9):
        batch = EvaluationBatch()
        fields = []
        for k in range(count):
            run_id, generation = "r" * int(rng.integers(0, 14)), int(rng.integers(0, 2**32))
            genome = genome_msg(run_id, generation, candidates(rng, 1)[0], "", k)
            result = EpisodeResult(
                fitness=float(rng.normal()),
                distance=float(rng.normal()),
                steps=int(rng.integers(0, 2**32)),
                end_reason=list(EndReason)[k % 4],
                genes_appended=int(rng.integers(0, 2**32)),
                sim_time=float(rng.uniform(0, 20)),
                wall_time=float(rng.uniform(0, 1)),
            )
            worker = "w" * int(rng.integers(1, 11))
            fields.append(evaluation_fields(genome, worker, result))
            batch.evaluations.append(evaluation_msg(genome, worker, result))
        eps = [int(e) for e in rng.integers(0, 5, count)] if episodes else []
        batch.episodes = eps
        batch.nonce = int(rng.integers(0, 2**63))
        assert_same_cdr(cdr.evaluation_batch_bytes(fields, eps, batch.nonce), batch)
        assert_same_cdr(cdr.evaluation_batch_bytes(batch.evaluations, eps, batch.nonce), batch)
        evals, got_eps = cdr.evaluation_batch(cdr.evaluation_batch_bytes(fields, eps, batch.nonce))
        assert evals == fields and got_eps == eps


def test_evaluation_batch_refuses_every_truncation_and_garbage(rng):
    from npc_ga_msgs.msg import EvaluationBatch

    batch = EvaluationBatch()
    genome = genome_msg("run", 1, candidates(rng, 1)[0], "w1", 0)
    end = EpisodeResult(
        fitness=1.0, distance=0.5, steps=3, end_reason=EndReason.FALL, genes_appended=0, sim_time=0.1, wall_time=0.0
    )
    batch.evaluations = [evaluation_msg(genome, "w1", end)] * 2
    data = serialize_message(batch)
    # the nonce (8 bytes, maybe after 4 of padding) and the mac (4) are not read here
    for cut in range(len(data) - 16):
        with pytest.raises((ValueError, struct.error)):
            cdr.evaluation_batch(data[:cut])
    for junk in (b"", b"\x01\x00\x00\x00" + bytes(8), b"\x00\x01\x00\x00\xff\xff\xff\xff" + bytes(16)):
        with pytest.raises((ValueError, struct.error)):
            cdr.evaluation_batch(junk)
    bad = bytearray(data)
    bad[8:11] = b"\xff\xfe\xfd"  # the first run id's length: far beyond the message
    with pytest.raises(ValueError, match=r"evaluations\[0\] does not fit"):
        cdr.evaluation_batch(bytes(bad))
    # data[8:12] is the first run id's length (4: 'run' and its NUL), data[12:16] its bytes
    for at, byte, why in ((12, 0xFF, "utf-8"), (15, ord("x"), "NUL")):
        bad = bytearray(data)
        bad[at] = byte
        with pytest.raises(ValueError, match=why):
            cdr.evaluation_batch(bytes(bad))


def random_fields(rng, count: int, ends=tuple(r.value for r in EndReason)) -> list:
    """Return `count` EvaluationFields of strings of every length mod 8 and numbers of every size."""
    return [
        cdr.EvaluationFields(
            "r" * int(rng.integers(0, 14)),
            int(rng.integers(0, 2**32)),
            int(rng.integers(0, 2**32)),
            "w" * int(rng.integers(1, 11)),
            int(rng.integers(0, 2**32)),
            float(rng.normal()),
            float(rng.normal()),
            int(rng.integers(0, 2**32)),
            int(rng.integers(0, 2**32)),
            ends[int(rng.integers(0, len(ends)))],
            float(rng.uniform(0, 20)),
            float(rng.uniform(0, 1)),
        )
        for _ in range(count)
    ]


@pytest.mark.parametrize("episodes", [False, True])
def test_evaluation_columns_read_what_evaluation_batch_reads(rng, episodes):
    for count in (0, 1, 2, 3, 9, 40):
        fields = random_fields(rng, count)
        eps = [int(e) for e in rng.integers(0, 5, count)] if episodes else []
        data = cdr.evaluation_batch_bytes(fields, eps, int(rng.integers(0, 2**63)))
        columns = cdr.evaluation_columns(data)
        assert (columns.fields(), columns.episodes) == cdr.evaluation_batch(data) == (fields, eps)
        assert columns.rows.dtype == cdr.ROW and len(columns.texts) == len(set(columns.texts))


def test_evaluation_records_are_evaluation_of_each(rng):
    import math

    odd = [
        cdr.EvaluationFields("r", 1, 2, "w", 3, value, -value, 4, 5, "fall", abs(value), 0.0)
        for value in (math.nan, -0.0, math.inf, 5e-324, -1.5)
    ]
    for count in (0, 1, 7, 60):
        fields = random_fields(rng, count) + odd
        columns = cdr.evaluation_columns(cdr.evaluation_batch_bytes(fields))
        assert cdr.evaluation_records(columns.rows, columns.texts) == [cdr.evaluation(f) for f in fields]


def test_evaluation_columns_of_many_distinct_strings_are_read_in_python(rng):
    # more distinct (run id, worker, end reason) than the compiled reader keeps
    ends = tuple(f"end{k}" for k in range(100))
    fields = random_fields(rng, 300, ends)
    data = cdr.evaluation_batch_bytes(fields, [], 1)
    columns = cdr.evaluation_columns(data)
    assert len(columns.texts) > 64 and columns.fields() == fields


def test_evaluation_columns_refuse_what_evaluation_batch_refuses(rng):
    fields = random_fields(rng, 3)
    data = cdr.evaluation_batch_bytes(fields, [0, 1, 2], 5)
    for cut in range(len(data) - 16):  # the nonce and mac are not read
        with pytest.raises((ValueError, struct.error)):
            cdr.evaluation_columns(data[:cut])
    with pytest.raises(ValueError, match="not little-endian CDR"):
        cdr.evaluation_columns(b"\x01\x00\x00\x00" + bytes(8))
    with pytest.raises(ValueError, match="cannot fit"):
        cdr.evaluation_columns(b"\x00\x01\x00\x00\xff\xff\xff\xff" + bytes(16))
    n_run = len(fields[0].run_id) + 1  # data[8:12] is the first run id's length, then its bytes
    for at, byte, why in ((8, 0, "0 bytes"), (10, 0xFF, r"evaluations\[0\] does not fit"), (11 + n_run, 1, "NUL")):
        bad = bytearray(data)
        bad[at] = byte
        with pytest.raises(ValueError, match=why):
            cdr.evaluation_columns(bytes(bad))
    if n_run > 1:
        bad = bytearray(data)
        bad[12] = 0xFF
        with pytest.raises(ValueError, match="utf-8"):
            cdr.evaluation_columns(bytes(bad))


@pytest.mark.parametrize("episodes", [False, True])
def test_recipe_batch_is_serialize_message_of_recipe_message(rng, episodes):
    from npc_ga.nodes.recipe_wire import recipe_message

    hashes = rng.integers(0, 2**64, 2000, dtype=np.uint64)
    for run_id in ("147d0209a6aa", "r", ""):
        for size in (1, 2, 5, 64):
            tasks = [(int(i), int(a)) for i, a in zip(rng.choice(2000, size, replace=False), rng.integers(0, 9, size))]
            eps = [k % 4 for k in range(size)] if episodes else []
            msg = recipe_message(run_id, 77, tasks, eps, hashes)
            ours = cdr.recipe_batch(
                run_id, 77, [i for i, _ in tasks], [a for _, a in tasks], eps, hashes[[i for i, _ in tasks]]
            )
            assert_same_cdr(ours, msg)
            msg.nonce = 2**40 + 3
            assert_same_cdr(
                cdr.recipe_batch(
                    run_id,
                    77,
                    [i for i, _ in tasks],
                    [a for _, a in tasks],
                    eps,
                    hashes[[i for i, _ in tasks]],
                    2**40 + 3,
                ),
                msg,
            )


def test_a_rebuilt_genome_is_read_as_its_genome_message_is(rng):
    from npc_ga.genes import GeneSpec
    from npc_ga.nodes.messages import RebuiltGenome, genome_from_msg

    spec = GeneSpec()
    c = candidates(rng, 1)[0]
    genes = np.ascontiguousarray(c.genome, dtype=np.float32)
    rebuilt = RebuiltGenome("r", 3, c.index, "w1", 0, c.growth_seed, genes)
    sent = genome_from_msg(genome_msg("r", 3, c, "w1", 0), spec, 250)
    got = genome_from_msg(rebuilt, spec, 250)
    assert got.dtype == sent.dtype and np.array_equal(got, sent)
    for bad, max_genes in ((genes[:, :35], 250), (genes.reshape(-1), 250), (genes, len(genes) - 1)):
        with pytest.raises(ConfigError, match=r"genome='shape \("):
            genome_from_msg(rebuilt._replace(genes=bad), spec, max_genes)
