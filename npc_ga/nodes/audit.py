"""Check workers' answers before the run uses them: the coordinator simulates some of them again.

An episode is a pure function of (config, genome, growth seed, generation,
episode), so an answer can be checked by simulating its task once more. Which
answers the coordinator checks:

- every answer that would be a new best of the run ('best'): a lie cannot become
  the run's best;
- every failed episode, a NaN fitness ('failed'): rare in an honest run, and
  the cheapest way to sink an individual;
- a share `coordinator.audit_rate` of the others, drawn from (run seed,
  generation), so the same answers are checked whoever sends them ('sample');
- every answer of a worker that sent one that did not match ('untrusted').

An answer that does not match is replaced by the coordinator's own result, so the
run goes on exactly as the honest run would. Its worker is untrusted for the rest
of the run: its other answers of the generation are checked too, and it gets no
more work while a trusted worker is alive. Each mismatch is a Finding, recorded in
the bag (/npc_ga/audit) and named by `npc-ga report`.

No ROS here: the coordinator node feeds it answers (Evaluation messages or any
object with their fields) and records what it returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from npc_ga.ga import rng as keys

BEST, FAILED, SAMPLE, UNTRUSTED = "best", "failed", "sample", "untrusted"
CHECK = "check"  # the finding is of the answer of a worker that was checking another's
AUDITOR = "npc_ga_coordinator"  # the worker name of an answer the coordinator computed itself
CHECKED = ("fitness", "distance", "steps", "end_reason")  # and genes_appended, for a whole genome


@dataclass(frozen=True)
class Finding:
    """One answer that its task does not reproduce."""

    generation: int
    individual: int
    episode: int
    worker: str
    reason: str
    fields: tuple  # the differing fields
    claimed: object  # the answer as received
    found: object  # the coordinator's result, as an answer of the same task

    def describe(self) -> str:
        diffs = ", ".join(
            f"{k} {getattr(self.claimed, k)!r} (simulated {getattr(self.found, k)!r})" for k in self.fields
        )
        task = f"generation {self.generation} individual {self.individual}"
        if self.episode:
            task += f" episode {self.episode}"
        return f"worker {self.worker!r} sent {task} with {diffs}"


def _same(a, b) -> bool:
    # a failed episode's NaN is data: NaN claimed and NaN simulated agree
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def leader_to_check(evaluations, checked, run_best: float) -> int | None:
    """Return the individual whose unchecked answer would be the run's new best, or None.

    That is the highest unchecked fitness of the generation, if it is above the
    run's best before it (any, while the run has none: NaN) and not below a
    checked one; ties with a checked one are checked too.

    Args:
        evaluations: each individual's answer (with a `fitness`), or None where none is taken.
        checked: the individuals whose answers the audit has checked.
        run_best: the run's best fitness before this generation, NaN for none.
    """
    top = checked_top = -math.inf
    leader = None
    for individual, msg in enumerate(evaluations):
        if msg is None or msg.fitness != msg.fitness:  # not taken, or NaN (checked as failed)
            continue
        if individual in checked:
            checked_top = max(checked_top, msg.fitness)
        elif msg.fitness > top:
            top, leader = msg.fitness, individual
    if leader is None or top < checked_top or not (run_best != run_best or top > run_best):
        return None
    return leader


class LiveAudit:
    """Which answers to check, the checks themselves, and who is untrusted.

    Args:
        config: the run config (its seed, coordinator.audit_best and audit_rate,
            and what the simulator needs).
        make_answer: (claimed answer, result) -> the answer to use instead, with
            the claimed one's run, generation, individual and attempt and the
            worker name AUDITOR (messages.evaluation_msg, in the node).
        simulator: the simulator of `config`; built by `prepare` or the first check if None.
    """

    def __init__(self, config, make_answer, simulator=None):
        self.seed = config.seed
        self.best = config.coordinator.audit_best
        self.rate = float(config.coordinator.audit_rate)
        self._config = config
        self._make_answer = make_answer
        self._sim = simulator
        self.untrusted: dict[str, int] = {}  # worker -> answers of it that did not match
        self.checked = 0  # tasks simulated again
        self._sampled = np.zeros(0, bool)
        self._sampled_list: list = []

    @property
    def enabled(self) -> bool:
        """Whether any answer is ever checked."""
        return self.best or self.rate > 0

    def start_generation(self, generation: int, count: int) -> None:
        """Draw which of the generation's `count` individuals are checked as a sample."""
        if self.rate > 0:
            self._sampled = keys.keyed(self.seed, generation, keys.AUDIT).random(count) < self.rate
        else:
            self._sampled = np.zeros(count, bool)
        self._sampled_list = self._sampled.tolist()  # for batches of a few dozen, faster than numpy

    def reason(self, individual: int, workers, fitness: float, best: float) -> str | None:
        """Return why an individual's complete answer must be checked, or None.

        Args:
            individual: its index.
            workers: the names on its answers (one per episode task).
            fitness: its fitness as answered.
            best: the highest fitness the run has used so far (NaN for none).
        """
        if any(w in self.untrusted for w in workers):
            return UNTRUSTED
        if math.isnan(fitness):
            return FAILED if self.enabled else None
        if self.best and (math.isnan(best) or fitness > best):
            return BEST
        if 0 <= individual < self._sampled.size and self._sampled[individual]:
            return SAMPLE
        return None

    def unchecked(self, individuals: list, worker: str, fitness: list) -> list:
        """Return, per complete answer of `worker` as it comes, whether `reason` lets it pass unchecked
        (`best` +inf: a new best is checked as the generation's leader): its rules for a whole batch."""
        if worker in self.untrusted:
            return [False] * len(individuals)
        sampled, size, failed = self._sampled_list, len(self._sampled_list), self.enabled
        return [not (failed and f != f) and not (0 <= i < size and sampled[i]) for i, f in zip(individuals, fitness)]

    @staticmethod
    def differs(a, b, episodes: bool) -> tuple:
        """Return the fields in which two answers of the same task differ."""
        names = CHECKED if episodes else CHECKED + ("genes_appended",)
        return tuple(k for k in names if not _same(getattr(a, k), getattr(b, k)))

    def _simulate(self, genome, growth_seed: int, generation: int, episode: int, episodes: bool, like):
        """Return the coordinator's own answer to a task, as an answer like `like`."""
        sim = self._simulator()
        if episodes:
            result = sim.evaluate_episode(genome, generation, episode)
        else:
            result = sim.evaluate(genome, growth_seed=growth_seed, generation=generation)
        self.checked += 1
        return self._make_answer(like, result)

    def _false(self, answer, found, episode: int, episodes: bool, reason: str, findings: list) -> bool:
        """Record a Finding if `answer` is not the `found` one; return whether it was false."""
        bad = self.differs(answer, found, episodes)
        if bad:
            self.untrusted[answer.worker] = self.untrusted.get(answer.worker, 0) + 1
            task = (int(answer.generation), int(answer.individual), episode)
            findings.append(Finding(*task, answer.worker, reason, bad, answer, found))
        return bool(bad)

    def judge(self, genome, growth_seed: int, generation: int, claims: list, checks: list, episodes: bool, reason: str):
        """Compare each answer with another worker's answer to the same task; where they differ,
        the coordinator's own simulation decides. Return (the answers to use, the findings).

        Args:
            claims: the answers checked, one per task (see `check`).
            checks: another worker's answers to the same tasks, in the same order.
            reason: why the claims were checked; a false check answer's reason is CHECK.
        """
        used, findings = [], []
        for episode, (claim, second) in enumerate(zip(claims, checks)):
            if not self.differs(claim, second, episodes):
                used.append(claim)
                continue
            found = self._simulate(genome, growth_seed, generation, episode, episodes, claim)
            self._false(claim, found, episode, episodes, reason, findings)
            self._false(second, found, episode, episodes, CHECK, findings)
            used.append(found)
        return used, findings

    def check(self, genome, growth_seed: int, generation: int, answers: list, episodes: bool, reason: str):
        """Simulate each answer's task again; return (the answers to use, the findings).

        Args:
            genome: the genome as it was sent (float32, (genes, size)).
            growth_seed: its growth seed.
            generation: its generation.
            answers: the answers of the individual, one per episode task in episode
                order if `episodes`, else the one answer of the whole genome.
            episodes: whether the answers are of episode tasks.
            reason: why they are checked (see `reason`).

        Returns:
            The answers with each one that did not match replaced by the coordinator's
            own, and a Finding for each replaced one. Its worker is untrusted from now on.
        """
        used, findings = [], []
        for episode, answer in enumerate(answers):
            found = self._simulate(genome, growth_seed, generation, episode, episodes, answer)
            used.append(found if self._false(answer, found, episode, episodes, reason, findings) else answer)
        return used, findings

    def _simulator(self):
        if self._sim is None:
            from npc_ga.sim.behaviour import make_simulator  # DART loads only where answers are checked

            self._sim = make_simulator(self._config)
        return self._sim

    def prepare(self) -> None:
        """Build the simulator now: the first check, in the middle of a generation, then costs no more than the rest."""
        self._simulator()
