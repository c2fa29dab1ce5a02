import gc

import pytest

from npc_ga.nodes import heap


@pytest.fixture
def restored_collector():
    """Put the collector back as it was: the test process is not a node's own."""
    before = gc.get_threshold()
    yield
    gc.unfreeze()
    gc.set_threshold(*before)


def test_settle_freezes_the_start_up_objects_and_makes_young_collections_rare(restored_collector):
    gc.unfreeze()
    older = gc.get_threshold()[1:]
    cycle = []
    cycle.append(cycle)  # garbage only the collector finds
    del cycle
    heap.settle()
    assert gc.get_threshold() == (heap.GEN0_THRESHOLD, *older)
    assert gc.get_freeze_count() > 1000  # the modules, classes and functions loaded so far
    assert gc.get_count()[0] < 100  # collected just before
    assert heap.GEN0_THRESHOLD > 700  # rarer than CPython's default


# A node of a process of its own: it reports the collector's settings from its first
# callback, after run_node built it, and finishes.
NODE_OF_ITS_OWN = """
import gc, sys
from rclpy.node import Node
from rclpy.task import Future
from npc_ga.nodes.lifecycle import run_node

class Probe(Node):
    def __init__(self, context):
        super().__init__("heap_probe", context=context)
        self.finished = Future()
        self.create_timer(0.01, self.report)

    def report(self):
        if not self.finished.done():
            print(gc.get_threshold()[0], gc.get_freeze_count(), flush=True)
            self.finished.set_result(True)

sys.exit(run_node(Probe, "probe", args=["probe"]))
"""


def test_a_node_of_its_own_process_runs_with_the_collector_settled(run_in_own_process):
    out, _ = run_in_own_process(NODE_OF_ITS_OWN)
    threshold, frozen = (int(x) for x in out.split())
    assert threshold == heap.GEN0_THRESHOLD
    assert frozen > 1000
