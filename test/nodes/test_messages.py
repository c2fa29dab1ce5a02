"""A batch's evaluations judged at once (refused_evaluations) as check_evaluation judges each."""

import itertools
import math

import numpy as np
import pytest

from npc_ga.errors import ConfigError
from npc_ga.nodes import cdr
from npc_ga.nodes.messages import END_REASONS, check_evaluation, refused_evaluations

# values at and around every edge of the rules
EDGES = (0.0, -0.0, 1.5, -1e-300, -2.0, math.inf, -math.inf, math.nan, 1e308)


def refused_one(fields, **kw) -> bool:
    try:
        check_evaluation(fields, **kw)
    except ConfigError:
        return True
    return False


@pytest.mark.parametrize("negative_fitness", [False, True])
@pytest.mark.parametrize("episode", [False, True])
def test_refused_evaluations_refuse_what_check_evaluation_refuses(rng, negative_fitness, episode):
    ends = END_REASONS + ("", "falls", "x" * 50)
    fields = [
        cdr.EvaluationFields("run", 3, k, "w1", 0, fitness, distance, 7, 0, end, sim_time, wall_time)
        for k, (fitness, distance, sim_time, wall_time) in enumerate(itertools.product(EDGES, repeat=4))
        for end in (ends[k % len(ends)],)
    ]
    assert len(fields) == len(EDGES) ** 4
    columns = cdr.evaluation_columns(cdr.evaluation_batch_bytes(fields))
    got = refused_evaluations(columns, negative_fitness=negative_fitness, episode=episode)
    want = [refused_one(f, negative_fitness=negative_fitness, episode=episode) for f in fields]
    assert got.tolist() == want
    assert 0 < sum(want) < len(want)


def test_refused_evaluations_of_an_empty_batch():
    columns = cdr.evaluation_columns(cdr.evaluation_batch_bytes([]))
    assert refused_evaluations(columns).shape == (0,)
    assert np.asarray(refused_evaluations(columns)).dtype == bool


def test_refused_evaluations_of_a_batch_read_in_python_too():
    # more distinct strings than the compiled reader keeps: the rows are read in Python, their facts noted after
    fields = [
        cdr.EvaluationFields(f"run{k}", 3, k, "w1", 0, fitness, distance, 7, 0, "fall", sim_time, 0.5)
        for k, (fitness, distance, sim_time) in enumerate(itertools.product(EDGES, repeat=3))
    ]
    columns = cdr.evaluation_columns(cdr.evaluation_batch_bytes(fields))
    assert len(columns.texts) > 64
    got = refused_evaluations(columns)
    assert got.tolist() == [refused_one(f) for f in fields]
