"""A generation's kept rows: the last kept of each individual is its evaluation."""

import numpy as np
import pytest

from npc_ga.nodes import cdr
from npc_ga.nodes.kept_rows import KeptRows


def answer(individual, worker="w1", fitness=1.0, end="fall"):
    return cdr.EvaluationFields("run", 4, individual, worker, 0, fitness, 0.5, 10, 0, end, 0.2, 0.01)


def batch(answers):
    return cdr.evaluation_columns(cdr.evaluation_batch_bytes(answers))


def test_the_last_row_kept_of_each_individual_is_recorded_as_its_evaluation():
    kept = KeptRows(4)
    first = batch([answer(2, fitness=9.0), answer(0), answer(3, end="max_length")])
    kept.add_batch(first.rows, first.texts)
    kept.add(answer(1, worker="w2"))
    kept.add(answer(2, worker="coordinator", fitness=3.0))  # a checked answer replaced by its simulation
    again = batch([answer(3, worker="w3", fitness=7.0, end="flight")])
    kept.add_batch(again.rows, again.texts)
    want = [answer(0), answer(1, worker="w2"), answer(2, worker="coordinator", fitness=3.0)]
    want.append(answer(3, worker="w3", fitness=7.0, end="flight"))
    rows = kept.last()
    assert rows["individual"].tolist() == [0, 1, 2, 3]
    assert cdr.evaluation_records(rows, kept.texts) == [cdr.evaluation(a) for a in want]


def test_an_individual_without_a_kept_row_is_an_error():
    kept = KeptRows(3)
    part = batch([answer(0), answer(2)])
    kept.add_batch(part.rows, part.texts)
    with pytest.raises(ValueError, match="individual 1"):
        kept.last()
    with pytest.raises(ValueError, match="no row kept"):
        KeptRows(2).last()
    assert KeptRows(0).last().shape == (0,)
    assert np.asarray(KeptRows(0).last()).dtype == cdr.ROW
