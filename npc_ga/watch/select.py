"""`npc-ga select`: pick a run's most robust controller among its best, on held-out episodes.

A run's best fitness is scored on its generation's own episodes, the same for
every individual of that generation (common random numbers). A lucky draw of
pushes can therefore crown a controller that walks them and falls on others.
Model selection takes the K best distinct controllers of the run and runs each
on its nominal episode and on V randomized VALIDATE episodes with pushes, a
stream that neither training nor `npc-ga gait --trials` (TEST) uses. It keeps
the one that walks the most of them. `npc-ga gait --trials` then measures the
pick on episodes it has never met.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from npc_ga.errors import ConfigError
from npc_ga.record.errors import BagError


@dataclass(frozen=True)
class Finalist:
    """One of the K best controllers, run on the selection episodes."""

    generation: int
    individual: int
    fitness: float  # recorded, on its generation's training episodes
    nominal_walked: bool  # its nominal episode of `seconds` walked
    walked: int  # validation episodes that walked TRIAL_SECONDS
    mean_reward: float  # over the validation episodes
    nominal_distance: float = 0.0  # m forward on the nominal episode
    nominal_time: float = 0.0  # s the nominal episode lasted
    sim_time: float = 0.0  # s simulated by the nominal and validation episodes together

    @property
    def rank(self) -> tuple:
        """Larger is better: the nominal walk, then the validation walks, then their reward, then fitness."""
        return (self.nominal_walked, self.walked, self.mean_reward, self.fitness)


def top_distinct(reader, top: int) -> list[tuple[int, int, float, np.ndarray]]:
    """Return (generation, individual, fitness, genes) of the `top` best distinct genomes of the run.

    A genome kept by elitism is recorded in many generations: it counts once, at
    its first best-scoring record.
    """
    scored = []
    for g in reader.complete_generations():
        gen = reader.generation(g)  # read once: a controller genome is a few dozen floats
        genomes = {x["individual"]: x["forces"] for x in gen.genomes}
        for e in gen.evaluations:
            if not np.isfinite(e["fitness"]):
                continue
            if e["individual"] not in genomes:
                raise BagError(
                    reader.path,
                    f"individual {e['individual']} is not in generation {g} (it has {len(gen.genomes)} genomes)",
                )
            scored.append((e["fitness"], g, e["individual"], genomes[e["individual"]]))
    scored.sort(key=lambda x: (-x[0], x[1], x[2]))
    out, seen = [], set()
    for fitness, g, i, forces in scored:
        genes = np.asarray(forces, dtype=np.float64)
        key = genes.tobytes()
        if key in seen:
            continue
        seen.add(key)
        out.append((g, i, float(fitness), genes))
        if len(out) == top:
            break
    return out


def select(reader, config, top: int = 10, episodes: int = 10, seconds: float = 20.0, jobs: int = 1) -> list[Finalist]:
    """Run the `top` best distinct controllers of the run in `reader` on the selection episodes.

    Args:
        jobs: processes that run the finalists side by side; the result is the same
            for any count, each finalist's episodes being a pure function of its genes.

    Returns:
        The finalists, the pick first (best `Finalist.rank`), then the others by rank.

    Raises:
        ConfigError: not a controller run, or a bad count.
    """
    from npc_ga.watch.gait import TRIAL_SECONDS

    if config.genome.kind != "controller":
        raise ConfigError("genome.kind", config.genome.kind, "'controller': selection runs randomized episodes")
    for name, value in (("--top", top), ("--episodes", episodes), ("--jobs", jobs)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ConfigError(name, value, "an integer >= 1")
    if not seconds >= TRIAL_SECONDS:
        raise ConfigError("--seconds", seconds, f"a number >= {TRIAL_SECONDS:g}")
    tasks = [(g, i, fitness, genes, episodes, seconds) for g, i, fitness, genes in top_distinct(reader, top)]
    if jobs == 1 or len(tasks) < 2:
        from npc_ga.sim.behaviour import BehaviourSimulator

        sim = BehaviourSimulator(config)
        finalists = [_run_finalist(sim, t) for t in tasks]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn: a DART world does not survive a fork of a process that has one
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(
            min(jobs, len(tasks)), mp_context=context, initializer=start_process, initargs=(config.to_json(),)
        ) as pool:
            finalists = list(pool.map(pooled_finalist, tasks))
    return sorted(finalists, key=lambda f: f.rank, reverse=True)


_SIM = None  # a pool process's simulator of the run being selected from


def start_process(config_json: str) -> None:
    """Build a pool process's simulator of the run (a process pool's initializer)."""
    global _SIM
    from npc_ga.config import RunConfig
    from npc_ga.sim.behaviour import BehaviourSimulator

    _SIM = BehaviourSimulator(RunConfig.from_json(config_json))


def pooled_finalist(task) -> Finalist:
    """Run one finalist's task (as `select` builds it) in a pool process that start_process began."""
    return _run_finalist(_SIM, task)


def _run_finalist(sim, task) -> Finalist:
    """One finalist's nominal episode and validation episodes, on `sim` (the run's BehaviourSimulator)."""
    g, i, fitness, genes, episodes, seconds = task
    return validate(sim, g, i, fitness, genes, episodes, seconds)


def validate(sim, generation: int, individual: int, fitness: float, genes, episodes: int, seconds: float) -> Finalist:
    """Run one controller on its nominal episode of `seconds` and on `episodes` VALIDATE episodes.

    Args:
        sim: the run's BehaviourSimulator.
        generation, individual, fitness: what the run recorded of it.
        genes: its genes.

    Returns:
        Its Finalist: what it walked, and the simulated time that cost.
    """
    from npc_ga.sim.controller import conditions
    from npc_ga.sim.controller.gait import gait_facts
    from npc_ga.watch.gait import trial_episodes, walked

    nominal = sim.nominal(genes, seconds)
    target = sim.config.controller.target_speed
    facts = gait_facts(nominal.trajectory)
    nominal_walked = walked(facts, nominal.end_reason.value, target, seconds)
    trials = trial_episodes(sim, genes, episodes, conditions.VALIDATE)
    return Finalist(
        generation=generation,
        individual=individual,
        fitness=fitness,
        nominal_walked=nominal_walked,
        walked=sum(t["walked"] for t in trials),
        mean_reward=float(np.mean([t["reward"] for t in trials])) if trials else 0.0,
        nominal_distance=float(facts.distance),
        nominal_time=float(nominal.sim_time),
        sim_time=float(nominal.sim_time + sum(t["survival_time"] for t in trials)),
    )


def table_lines(finalists: list[Finalist], episodes: int, seconds: float) -> list[str]:
    """Return the finalists as a readable table, the pick marked."""
    out = [f"generation individual  fitness  nominal {seconds:g} s  walked of {episodes}  mean reward"]
    for k, f in enumerate(finalists):
        mark = "  <- picked" if k == 0 else ""
        out.append(
            f"{f.generation:10d} {f.individual:10d} {f.fitness:8.3f}  {'walks' if f.nominal_walked else 'falls':>13}"
            f"  {f.walked:12d}  {f.mean_reward:11.3f}{mark}"
        )
    return out
