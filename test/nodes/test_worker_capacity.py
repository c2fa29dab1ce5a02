"""How many genomes a worker asks to have in flight (its heartbeat's capacity), by default."""

from npc_ga.config import MAX_RECIPES_PER_MESSAGE
from npc_ga.nodes.worker import ADAPTIVE_WINDOW, MIN_CAPACITY, adaptive_capacity


def test_a_worker_asks_for_the_window_of_its_recent_tasks_within_bounds():
    # no task yet, and tasks of a long episode (a controller's): the floor
    assert adaptive_capacity([]) == MIN_CAPACITY
    assert adaptive_capacity([0.5, 0.7]) == MIN_CAPACITY
    # tasks of 1 ms (a short paper episode): the window's worth of them
    assert adaptive_capacity([0.001] * 10) == round(ADAPTIVE_WINDOW / 0.001)
    assert adaptive_capacity([0.0005, 0.0015]) == round(ADAPTIVE_WINDOW / 0.001)
    # tasks of microseconds (the null backend), and a clock that saw none pass: the ceiling
    assert adaptive_capacity([2e-6] * 5) == MAX_RECIPES_PER_MESSAGE
    assert adaptive_capacity([0.0]) == MAX_RECIPES_PER_MESSAGE
