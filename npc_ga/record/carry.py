"""Carry the recorded history of a resumed run into the bag of its continuation.

A resumed run's bag then holds the whole run, every generation from 0, so that
it can be reported, exported or resumed again by itself: resume chains of any
length need only their last bag.
"""

from __future__ import annotations

from npc_ga.record.reader import BagReader
from npc_ga.record.topics import TOPIC_GENERATIONS, TOPIC_RUN


def carry_history(source, writer) -> int:
    """Copy the run descriptions and every complete generation of bag `source` into `writer`.

    Messages keep their bytes and stamps, so a reader finds each generation where
    the source had it. The messages after the last complete generation's summary
    (a generation in progress when the run was killed) are left out: the resumed
    run simulates that generation again.

    Returns:
        The number of generations copied.

    Raises:
        BagError: `source` is unreadable, or a chunk of it is corrupt.
    """
    copied = 0
    pending = []  # the messages of the generation being copied, until its summary
    with BagReader(source) as reader:
        for topic, _msgtype, t_ns, data in reader.messages():
            if topic == TOPIC_RUN:
                writer.write(topic, data, t_ns)
                writer.end_generation()
            elif topic == TOPIC_GENERATIONS:
                for message in pending:
                    writer.write(*message)
                pending.clear()
                writer.write(topic, data, t_ns)
                writer.end_generation()
                copied += 1
            else:
                pending.append((topic, data, t_ns))
    return copied
