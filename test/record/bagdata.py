"""Synthetic npc_ga runs for the recording tests (messages serialized with the rosbags typestore)."""

from __future__ import annotations

import json

import numpy as np

from npc_ga.record.msgtypes import encode
from npc_ga.record.topics import (
    TOPIC_EVALUATIONS,
    TOPIC_GENERATIONS,
    TOPIC_GENOMES,
    TOPIC_RUN,
    TYPE_EVALUATION,
    TYPE_GENOME,
    TYPE_RUN,
    TYPE_SUMMARY,
)

RUN_ID = "5eed0123abcd"
BODIES = 12
CONFIG = {"genome": {"bodies": BODIES, "low": -100.0, "high": 100.0, "encoding": "int"}, "ga": {"population": 4}}
T0 = 1_700_000_000_000_000_000


def run_description(seed: int = 7) -> dict:
    return {
        "run_id": RUN_ID,
        "seed": seed,
        "config_json": json.dumps(CONFIG),
        "parent_run_id": "",
        "start_generation": 0,
        "body_count": BODIES,
        "gene_size": BODIES * 3,
        "npc_ga_version": "0.1.0",
        "stamp": {"sec": 1_700_000_000, "nanosec": 5},
    }


def generation_messages(g: int, population: int, genes: int, seed: int = 0):
    """Return [(topic, fields, t_ns)] of generation g: genomes, evaluations, then the summary."""
    rng = np.random.default_rng([seed, g])
    t = T0 + (g + 1) * 1_000_000_000
    out = []
    fit = []
    for i in range(population):
        n = genes + int(rng.integers(0, 3))
        forces = rng.integers(-100, 101, size=(n, BODIES * 3)).astype(np.float32)
        out.append(
            (
                TOPIC_GENOMES,
                {
                    "run_id": RUN_ID,
                    "generation": g,
                    "individual": i,
                    "worker": f"w{i % 2}",
                    "attempt": 0,
                    "gene_count": n,
                    "body_count": BODIES,
                    "growth_seed": int(rng.integers(0, 2**63)),
                    "forces": forces,
                    "parents": [] if g == 0 else [i, (i + 1) % population],
                    "origin": "random",
                },
                t + 10 * i,
            )
        )
    for i in range(population):
        f = float(rng.uniform(0, 30))
        fit.append(f)
        out.append(
            (
                TOPIC_EVALUATIONS,
                {
                    "run_id": RUN_ID,
                    "generation": g,
                    "individual": i,
                    "worker": f"w{i % 2}",
                    "attempt": 0,
                    "fitness": f,
                    "distance": f / 10,
                    "steps": 10,
                    "genes_appended": 0,
                    "end_reason": "fall",
                    "sim_time": 0.2,
                    "wall_time": 0.01,
                },
                t + 100_000 + 10 * i,
            )
        )
    best = int(np.argmax(fit))
    out.append((TOPIC_GENERATIONS, summary(g, fit, best), t + 500_000))
    return out


def summary(g, fit, best, **extra):
    s = {
        "run_id": RUN_ID,
        "generation": g,
        "best_fitness": max(fit),
        "mean_fitness": float(np.mean(fit)),
        "median_fitness": float(np.median(fit)),
        "worst_fitness": min(fit),
        "best_individual": best,
        "best_distance": max(fit) / 10,
        "best_steps": 10,
        "diversity": 1.5,
        "genes_mean": 20.0,
        "genes_min": 19,
        "genes_max": 22,
        "evaluations_total": (g + 1) * len(fit),
        "resent": 0,
        "dropped": 0,
        "workers_alive": 2,
        "wall_time": 1.25,
        "evaluations_per_s": len(fit) / 1.25,
        "stop_reason": "",
    }
    s.update(extra)
    return s


TYPES = {
    TOPIC_RUN: TYPE_RUN,
    TOPIC_GENOMES: TYPE_GENOME,
    TOPIC_EVALUATIONS: TYPE_EVALUATION,
    TOPIC_GENERATIONS: TYPE_SUMMARY,
}


def write_run(writer, generations: int, population: int = 4, genes: int = 20, start: int = 0):
    """Write a run description and `generations` generations; return [(topic, cdr, t_ns)] written."""
    written = []
    if start == 0:
        data = encode(run_description(), TYPE_RUN)
        writer.write(TOPIC_RUN, data, T0)
        written.append((TOPIC_RUN, data, T0))
    for g in range(start, start + generations):
        for topic, fields, t in generation_messages(g, population, genes):
            data = encode(fields, TYPES[topic])
            writer.write(topic, data, t)
            written.append((topic, data, t))
        writer.end_generation()
    return written


def chatter_bag(path, plugin=None):
    """Write another program's bag at `path`: one std_msgs/String on /chatter; return the path."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types["std_msgs/msg/String"]
    with Writer(path, version=9, storage_plugin=plugin or StoragePlugin.MCAP) as w:
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        w.write(c, 1, store.serialize_cdr(String(data="hi"), "std_msgs/msg/String"))
    return path
