"""The cyclic garbage collector's settings for a node's own process.

A coordinator at population 1,000 makes some thousands of container objects a
generation (candidates, answers, records) and frees nearly all of them by their
reference counts. With CPython's defaults the collector still ran a young
collection every 700 net allocations and, every hundred of those, traversed
every object of the process, rclpy's, numpy's and the config's (some 57,000):
measured in one process, 60-80 ms over 30 generations, 2-2.7 us of the
coordinator's 20-30 us per individual. The objects made at start-up live as
long as the process, so they are frozen out of every collection, and young
collections come every GEN0_THRESHOLD net allocations: none in those 30
generations, while a cycle of garbage still goes within a few generations.
"""

from __future__ import annotations

import gc

GEN0_THRESHOLD = 10_000  # net container allocations between young collections (CPython's default: 700)


def settle() -> None:
    """Collect once, freeze what is left (the process's start-up objects), and make young collections rarer."""
    gc.collect()
    gc.freeze()
    _, older, oldest = gc.get_threshold()
    gc.set_threshold(GEN0_THRESHOLD, older, oldest)
