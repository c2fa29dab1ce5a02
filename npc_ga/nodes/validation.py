"""Validate a controller run's leaders as the run goes, so that the run's best is a walker, not a lucky one.

A controller's training fitness is the mean over the few episodes its generation
drew, the same for every individual of that generation (common random numbers).
A generation that drew easy episodes can crown a controller that falls on the
next push. So each generation's leader whose training fitness ranks among the
run's `controller.validate_top` best leaders so far is run on the nominal
episode and on `controller.validate_episodes` pushed episodes of the VALIDATE
stream (the same for every leader; neither training nor `npc-ga gait --trials`
draws from it), as `npc-ga select` does after a run.

The validations run in one process of their own beside the coordinator, so the
coordinator's callbacks never wait for a simulation; which leaders are validated
depends only on the training fitnesses, and a validation only on the genes, so a
run's record is the same whatever the timing. They never change the search: the
engine sees training fitness only.
"""

from __future__ import annotations

import bisect
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from npc_ga.watch.select import Finalist, pooled_finalist, start_process


class LeaderValidation:
    """Decides which leaders to validate, and validates them in a process of its own.

    Args:
        config: the run config (a controller run's).
        done: (generation, individual) of leaders already validated (a resumed run's bag).
    """

    def __init__(self, config, done=()):
        cfg = config.controller
        self.top = cfg.validate_top
        self.episodes = cfg.validate_episodes
        self.seconds = cfg.validate_seconds
        self._json = config.to_json()
        self._done = set(done)
        self._scores: list[float] = []  # the run's best leader fitnesses, ascending, at most `top`
        self._seen: set = set()  # genes of the leaders counted, as bytes: a kept elite counts once
        self._pending: list = []  # the futures of the validations sent, in the order sent
        self._pool = None
        self.validated = 0
        self.sim_time = 0.0  # s simulated by the validations taken

    @property
    def enabled(self) -> bool:
        return self.top > 0

    def start(self) -> None:
        """Start the validation process (spawned: a DART world does not survive a fork)."""
        if self.enabled and self._pool is None:
            context = multiprocessing.get_context("spawn")
            self._pool = ProcessPoolExecutor(1, mp_context=context, initializer=start_process, initargs=(self._json,))

    def consider(self, generation: int, individual: int, fitness: float, genes) -> bool:
        """Count a generation's leader; validate it if it ranks among the run's best leaders.
        Return whether it was sent to be validated."""
        if not self.enabled or not math.isfinite(fitness):
            return False
        genes = np.asarray(genes, dtype=np.float64).ravel()
        key = genes.tobytes()
        if key in self._seen:
            return False
        if len(self._scores) >= self.top and fitness <= self._scores[0]:
            return False
        self._seen.add(key)
        bisect.insort(self._scores, fitness)
        del self._scores[: max(0, len(self._scores) - self.top)]
        if (generation, individual) in self._done:
            return False  # validated before a resume: its record is in the bag
        self.start()
        task = (generation, individual, float(fitness), genes, self.episodes, self.seconds)
        self._pending.append(self._pool.submit(pooled_finalist, task))
        return True

    def poll(self) -> list[Finalist]:
        """Return the validations finished so far, in the order they were sent."""
        out = []
        while self._pending and self._pending[0].done():
            out.append(self._take(self._pending.pop(0)))
        return out

    def drain(self) -> list[Finalist]:
        """Wait for every validation sent, and return them in order."""
        out = [self._take(future) for future in self._pending]
        self._pending.clear()
        return out

    def _take(self, future) -> Finalist:
        result = future.result()
        self.validated += 1
        self.sim_time += result.sim_time
        return result

    def close(self) -> None:
        """End the validation process (what is still running is dropped)."""
        if self._pool is not None:
            for future in self._pending:
                future.cancel()
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
