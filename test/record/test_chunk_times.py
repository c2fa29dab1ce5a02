"""ChunkTimes finds the chunks of a time window as a look at every chunk would."""

import numpy as np

from npc_ga.record.mcap_io import Chunk, ChunkTimes


def chunk(start: int, end: int) -> Chunk:
    return Chunk(0, 0, start, end, 0, 0, "", 0, 0)


def every_chunk(chunks, start, stop):
    """The plain definition: a chunk overlaps when it starts before stop and ends at or after start."""
    hits = [
        (c.start_time, i)
        for i, c in enumerate(chunks)
        if (stop is None or c.start_time < stop) and (start is None or c.end_time >= start)
    ]
    return [i for _, i in sorted(hits)]


def test_windows_over_sequential_and_overlapping_chunks_match_the_plain_definition():
    rng = np.random.default_rng(5)
    # in time order as a writer leaves them, then shuffled with overlaps, ties and a long chunk
    sequential = [chunk(10 * i, 10 * i + 9) for i in range(40)]
    starts = rng.integers(0, 400, 60)
    mixed = [chunk(int(s), int(s + rng.integers(0, 30))) for s in starts] + [chunk(5, 390), chunk(100, 100)]
    for chunks in (sequential, mixed, [], [chunk(3, 3)]):
        times = ChunkTimes(chunks)
        windows = [(None, None), (None, 50), (50, None), (100, 101), (100, 100), (0, 400), (395, 500), (-5, 0)]
        windows += [tuple(sorted(int(x) for x in rng.integers(-10, 420, 2))) for _ in range(200)]
        for start, stop in windows:
            assert times.overlapping(start, stop) == every_chunk(chunks, start, stop), (start, stop)


def test_a_window_in_a_file_of_100000_chunks_finds_its_two():
    chunks = [chunk(10 * i, 10 * i + 9) for i in range(100_000)]
    times = ChunkTimes(chunks)
    assert times.overlapping(500_000, 500_015) == [50_000, 50_001]
