"""Which genome goes to which worker: flow control, liveness and re-sends (no ROS here).

The coordinator node owns one Dispatcher and feeds it heartbeats, results and the
clock; the Dispatcher answers with assignments. Keeping this free of rclpy makes
the rules (a few genomes in flight per worker, re-send when a worker goes silent,
drop duplicates and stale answers) testable without a ROS graph.
"""

from __future__ import annotations

import heapq
from collections import deque
from dataclasses import dataclass, field
from itertools import islice, repeat
from typing import NamedTuple

ACCEPTED = "accepted"
STALE = "stale"  # another generation
DUPLICATE = "duplicate"  # that individual already has a result
UNASSIGNED = "unassigned"  # no such (individual, worker, attempt) was ever sent
OUT_OF_RANGE = "out_of_range"

# A genome still out at a generation's tail, while a worker is idle, is late after
# BACKUP_FACTOR times the typical answer time (the median of the last TYPICAL_OF
# answers), and at least BACKUP_MIN seconds: it then gets a copy on the idle worker.
BACKUP_FACTOR = 2.0
BACKUP_MIN = 1.0
TYPICAL_OF = 64


@dataclass
class WorkerSlot:
    """What the coordinator knows of one worker."""

    name: str
    capacity: int
    last_seen: float
    ready: bool = False  # its genome topic is matched, so sends are not lost
    in_flight: dict = field(default_factory=dict)  # individual -> (attempt, sent_at)
    incarnation: tuple = ()  # (host, pid) of the process behind the name, if it says


class Assignment(NamedTuple):
    """Send individual `individual` to `worker` as attempt number `attempt`."""

    individual: int
    worker: str
    attempt: int


class Dispatcher:
    """Assigns the individuals of one generation at a time to live workers."""

    def __init__(self, in_flight_per_worker: int, worker_timeout: float, eval_deadline: float, batch_size: int = 1):
        self.in_flight_per_worker = in_flight_per_worker
        # A worker is topped up only once it has room for a whole batch (or for its
        # share of what is left), so genomes travel in batches, not one by one.
        self.batch_size = max(1, min(batch_size, in_flight_per_worker))
        self.worker_timeout = worker_timeout
        self.eval_deadline = eval_deadline
        self.workers: dict[str, WorkerSlot] = {}
        self.generation = -1
        self._pending: deque[int] = deque()  # queued individuals, in send order
        self._queued: set[int] = set()  # the same, for membership tests in O(1)
        self._done: set[int] = set()
        self._count = 0
        self._rank: dict[int, int] = {}
        self._attempts: dict[int, int] = {}
        self._issued: set[tuple[int, str, int]] = set()
        self.resent = 0
        self.dropped = 0
        self.stolen = 0
        self._stolen: set[int] = set()
        self._revoked: dict[str, list[tuple[int, int]]] = {}
        self._checks: deque[int] = deque()  # answered tasks sent again to check the answer, in order
        self._exclude: dict[int, frozenset] = {}  # such a task -> the workers it must not go to
        self._durations: deque[float] = deque(maxlen=TYPICAL_OF)  # s from send to answer, the last ones
        self._backed_up: set[int] = set()  # tasks of the generation given a copy on an idle worker
        self.backups = 0

    def start_generation(self, generation: int, count: int, order=None) -> None:
        """Forget the last generation and queue individuals 0..count-1.

        Args:
            order: the individuals in the order to send them (default by index).
                Longest genomes first shortens the generation's tail, where one
                worker still simulates while the others wait; results are
                collected by index, so the order never changes the run.
        """
        self.generation = generation
        self._count = count
        pending = list(range(count)) if order is None else [int(i) for i in order]
        if sorted(pending) != list(range(count)):
            raise ValueError(f"order must be a permutation of 0..{count - 1}")
        self._pending = deque(pending)
        self._queued = set(pending)
        self._rank = {individual: rank for rank, individual in enumerate(pending)}
        self._done = set()
        self._attempts = {}
        self._issued = set()
        self.resent = 0
        self.dropped = 0
        self.stolen = 0
        self._stolen = set()
        self._revoked = {}
        self._checks = deque()
        self._exclude = {}
        self._backed_up = set()
        self.backups = 0
        for slot in self.workers.values():
            slot.in_flight.clear()

    @property
    def done(self) -> bool:
        """Return whether every individual of the generation has a result."""
        return self._count > 0 and len(self._done) == self._count

    @property
    def queued(self) -> int:
        """Return how many tasks of the generation wait to be sent (again)."""
        return len(self._pending)

    @property
    def results(self) -> int:
        """Return how many individuals of the generation have a result."""
        return len(self._done)

    def heartbeat(
        self, name: str, capacity: int, now: float, incarnation: tuple = (), idle: bool = False
    ) -> WorkerSlot:
        """Note that worker `name` is alive and wants `capacity` genomes in flight.

        A heartbeat of another process under a known name (`incarnation`, its host
        and pid, changed: a worker restarted under its old name) means the genomes
        in flight to the old one are lost: they are queued again at once, not after
        `eval_deadline`. So are those sent to it more than `worker_timeout` ago when
        it says it is `idle` with nothing queued: it skipped them (a revocation
        it was sent, or a genome it refused) or never got them.
        """
        incarnation = tuple(incarnation)
        slot = self.workers.get(name)
        if slot is None:
            slot = self.workers[name] = WorkerSlot(name, capacity, now, incarnation=incarnation)
        elif incarnation and slot.incarnation and incarnation != slot.incarnation:
            lost = [i for i in slot.in_flight if i not in self._done]
            slot.in_flight.clear()
            self._requeue(lost)
        elif idle and slot.in_flight:
            lost = [i for i, (_a, sent_at) in slot.in_flight.items() if now - sent_at > self.worker_timeout]
            for i in lost:
                del slot.in_flight[i]
            self._requeue([i for i in lost if i not in self._done])
        if incarnation:
            slot.incarnation = incarnation
        slot.capacity = max(1, int(capacity))
        slot.last_seen = now
        return slot

    def _requeue(self, individuals: list[int]) -> None:
        """Queue `individuals` again, in the generation's own order (never timing's)."""
        checks = [i for i in individuals if i in self._exclude]
        if checks:
            self._checks.extend(i for i in checks if i not in self._checks)
            individuals = [i for i in individuals if i not in self._exclude]
        if individuals:
            self.resent += len(individuals)
            self._queued |= set(individuals)
            self._pending = deque(sorted(self._queued, key=self._rank.__getitem__))

    def check(self, individual: int, exclude) -> None:
        """Send an answered task again, to a worker not in `exclude`, to check the answer it got.

        The task counts as not done until that second answer is accepted; it goes
        before the queue, to the first free worker it may go to, and is never moved
        at a tail (a thief could be one it must not go to).
        """
        self._done.discard(individual)
        self._exclude[individual] = frozenset(exclude)
        if individual not in self._checks:
            self._checks.append(individual)

    def unservable(self, now: float) -> list[int]:
        """Return the queued checks that no ready live worker may take (say, all are excluded)."""
        live = [s.name for s in self._live(now)]
        return [i for i in self._checks if all(name in self._exclude[i] for name in live)]

    def withdraw(self, individual: int) -> None:
        """Take a queued check back: its task is done (the coordinator checks the answer itself)."""
        if individual in self._checks:
            self._checks.remove(individual)
        self._exclude.pop(individual, None)
        self._done.add(individual)

    def release(self, name: str) -> int:
        """Queue again the genomes in flight to worker `name` (it is no longer trusted); return how many.

        Its answers to them still count if they come first: the coordinator checks them.
        """
        slot = self.workers.get(name)
        if slot is None:
            return 0
        lost = [i for i in slot.in_flight if i not in self._done]
        slot.in_flight.clear()
        self._requeue(lost)
        return len(lost)

    def set_ready(self, name: str, ready: bool) -> None:
        """Mark whether sends to worker `name` can be delivered now."""
        if name in self.workers:
            self.workers[name].ready = ready

    def alive(self, now: float) -> list[str]:
        """Return the names of workers heard from within the timeout."""
        return [n for n, s in self.workers.items() if now - s.last_seen <= self.worker_timeout]

    def expire(self, now: float) -> list[int]:
        """Requeue the genomes of silent workers and of overdue answers; return them."""
        requeued = []
        for name in list(self.workers):
            slot = self.workers[name]
            silent = now - slot.last_seen > self.worker_timeout
            for individual, (_attempt, sent_at) in list(slot.in_flight.items()):
                if silent or now - sent_at > self.eval_deadline:
                    del slot.in_flight[individual]
                    if individual not in self._done:
                        requeued.append(individual)
            if silent:
                del self.workers[name]
        self._requeue(requeued)
        return requeued

    def assign(self, now: float) -> list[Assignment]:
        """Fill the free in-flight slots of ready live workers from the queue.

        Returns the assignments grouped by worker, in queue order within each.
        """
        live = self._live(now)
        if not live:
            return []
        if self._checks:
            return self._assign_checks(live, now) + self.assign_queued(live, now)
        return self.assign_queued(live, now)

    def _live(self, now: float) -> list[WorkerSlot]:
        """Return the ready workers heard from within the timeout."""
        return [s for s in self.workers.values() if s.ready and now - s.last_seen <= self.worker_timeout]

    def _assign_checks(self, live: list[WorkerSlot], now: float) -> list[Assignment]:
        """Give each queued check to the least loaded free worker it may go to."""
        out = []
        for individual in list(self._checks):
            free = [
                s
                for s in live
                if s.name not in self._exclude[individual]
                and len(s.in_flight) < min(s.capacity, self.in_flight_per_worker)
            ]
            if not free:
                continue
            slot = min(free, key=lambda s: len(s.in_flight))
            self._checks.remove(individual)
            out.append(self._issue(individual, slot, now))
        return out

    def _issue(self, individual: int, slot: WorkerSlot, now: float) -> Assignment:
        attempt = self._attempts.get(individual, -1) + 1
        self._attempts[individual] = attempt
        self._issued.add((individual, slot.name, attempt))
        slot.in_flight[individual] = (attempt, now)
        return Assignment(individual, slot.name, attempt)

    def assign_queued(self, live: list[WorkerSlot], now: float) -> list[Assignment]:
        """Fill the free in-flight slots of `live` workers from the queue (or, if it is empty, steal)."""
        if not self._pending:
            return self._steal(live, now)
        slots = live
        limit = {s.name: min(s.capacity, self.in_flight_per_worker) for s in slots}
        # Near the end of a generation a whole batch would leave other workers idle:
        # then a worker's share of what is left is enough.
        threshold = min(self.batch_size, -(-len(self._pending) // len(slots)))
        slots = [s for s in slots if limit[s.name] - len(s.in_flight) >= min(threshold, limit[s.name])]
        # Round robin, so that what is left is spread over all workers at once: in turn j, each
        # worker with room for more than j genomes gets the next one.
        rooms = [limit[s.name] - len(s.in_flight) for s in slots]
        order = (k for j in range(max(rooms, default=0)) for k, room in enumerate(rooms) if room > j)
        turns = list(islice(order, len(self._pending)))
        pending = self._pending
        taken = [pending.popleft() for _ in turns]
        self._queued.difference_update(taken)
        given: list[list] = [[] for _ in slots]
        for k, individual in zip(turns, taken):
            given[k].append(individual)
        out = []
        for slot, individuals in zip(slots, given):
            if individuals:
                out += self._issue_many(individuals, slot, now)
        return out

    def _issue_many(self, individuals: list, slot: WorkerSlot, now: float) -> list[Assignment]:
        """_issue each of `individuals` to `slot`, in order."""
        get = self._attempts.get
        attempts = [get(i, -1) + 1 for i in individuals]
        self._attempts.update(zip(individuals, attempts))
        name = slot.name
        self._issued.update(zip(individuals, repeat(name), attempts))
        slot.in_flight.update(zip(individuals, zip(attempts, repeat(now))))
        return list(map(Assignment, individuals, repeat(name), attempts))

    def _steal(self, live: list[WorkerSlot], now: float) -> list[Assignment]:
        """At a generation's tail, move part of a busy worker's queue to an idle worker.

        The moved genomes are the ones sent last, the least likely to have started,
        and each is revoked at the busy worker (see `take_revocations`). A revocation
        that comes too late costs only a duplicate: both answers are issued ones, the
        first counts and the other is dropped, so the run does not change. Either
        way the generation ends when the work does, not when the unluckiest queue does.
        """
        out = self._move(live, now)
        return out + self._back_up(live, now)

    def _move(self, live: list[WorkerSlot], now: float) -> list[Assignment]:
        out = []
        # The busiest worker gives first (the first of equals in `live` order): a heap of
        # (-in flight, position), refreshed lazily, so that a tail costs O(W log W), not O(W^2).
        heap = [(-len(s.in_flight), k) for k, s in enumerate(live) if len(s.in_flight) >= 2]
        if not heap:
            return out  # nobody holds two or more: nothing to give
        heapq.heapify(heap)
        for thief_at, thief in enumerate(live):
            if thief.in_flight:
                continue
            victim = None
            while heap:
                size, k = heapq.heappop(heap)
                if -size != len(live[k].in_flight):
                    if len(live[k].in_flight) >= 2:
                        heapq.heappush(heap, (-len(live[k].in_flight), k))
                    continue
                victim, victim_at = live[k], k
                break
            if victim is None:
                break
            queued = [i for i in reversed(victim.in_flight) if i not in self._stolen and i not in self._exclude]
            take = queued[: min(len(victim.in_flight) // 2, self.batch_size, thief.capacity)]
            for individual in take:
                victim_attempt, _sent_at = victim.in_flight.pop(individual)
                self._revoked.setdefault(victim.name, []).append((individual, victim_attempt))
                self._stolen.add(individual)
                out.append(self._issue(individual, thief, now))
            self.stolen += len(take)
            for k, slot in ((victim_at, victim), (thief_at, thief)):
                if len(slot.in_flight) >= 2:
                    heapq.heappush(heap, (-len(slot.in_flight), k))
        return out

    def _back_up(self, live: list[WorkerSlot], now: float) -> list[Assignment]:
        """Give each late genome a copy on an idle worker, the oldest first, once.

        A worker that is alive but starved of CPU (or slow) holds its genome until
        it answers, and nothing is left to move: without a copy the generation would
        wait for it, up to the worker timeout. The copy is issued, not moved: the
        first answer counts and the other is dropped as a duplicate, so the run does
        not change; the generation then takes as long as the faster of the two.
        """
        idle = [s for s in live if not s.in_flight]
        if not idle or not self._durations:
            return []
        late_after = max(BACKUP_MIN, BACKUP_FACTOR * sorted(self._durations)[len(self._durations) // 2])
        late = sorted(
            (sent_at, individual)
            for slot in self.workers.values()
            for individual, (_attempt, sent_at) in slot.in_flight.items()
            if now - sent_at >= late_after and individual not in self._backed_up and individual not in self._exclude
        )
        out = []
        for (_sent_at, individual), slot in zip(late, idle):
            self._backed_up.add(individual)
            out.append(self._issue(individual, slot, now))
        self.backups += len(out)
        return out

    def take_revocations(self) -> dict[str, list[tuple[int, int]]]:
        """Return, and forget, the (individual, attempt) pairs moved away from each worker since the last call.

        The coordinator tells each of these workers to skip them: they were moved to
        an idle worker at the generation's tail.
        """
        revoked, self._revoked = self._revoked, {}
        return revoked

    def accept_batch(self, generation: int, tasks: list, worker: str, attempts: list, now: float | None = None) -> list:
        """Judge a batch of results of `worker`, task by task, as accept() does: the same verdicts,
        each taking effect before the next is judged; what is rare goes through accept() itself."""
        if generation != self.generation:
            self.dropped += len(tasks)
            return [STALE] * len(tasks)
        count, done, issued, attempt_of = self._count, self._done, self._issued, self._attempts.get
        rare = bool(self._queued or self._exclude)  # a task queued again or being checked
        slot = self.workers.get(worker)
        verdicts = []
        for task, attempt in zip(tasks, attempts):
            if rare and (task in self._queued or task in self._exclude) or not 0 <= task < count:
                verdicts.append(self.accept(generation, task, worker, attempt, now))
            elif task in done:
                self.dropped += 1
                verdicts.append(DUPLICATE)
            elif (task, worker, attempt) not in issued:
                self.dropped += 1
                verdicts.append(UNASSIGNED)
            else:
                done.add(task)
                if slot is not None:
                    sent = slot.in_flight.pop(task, None)
                    if now is not None and sent is not None and sent[0] == attempt:
                        self._durations.append(now - sent[1])
                if attempt_of(task, 0) > 0:  # re-sent or moved: it may still be in flight elsewhere
                    for other in self.workers.values():
                        other.in_flight.pop(task, None)
                verdicts.append(ACCEPTED)
        return verdicts

    def accept(self, generation: int, individual: int, worker: str, attempt: int, now: float | None = None) -> str:
        """Judge one result: ACCEPTED, or why it is dropped. `now` (the clock of assign) times the answer."""
        verdict = self._judge(generation, individual, worker, attempt)
        if verdict != ACCEPTED:
            self.dropped += 1
            return verdict
        self._done.add(individual)
        self._exclude.pop(individual, None)
        slot = self.workers.get(worker)
        if slot is not None:
            sent = slot.in_flight.pop(individual, None)
            if now is not None and sent is not None and sent[0] == attempt:
                self._durations.append(now - sent[1])
        if self._attempts.get(individual, 0) > 0:
            # Re-sent or moved: it may still be in flight elsewhere, or queued again.
            # Only then, so that an answer costs the same with 2 workers or 300.
            for other in self.workers.values():
                other.in_flight.pop(individual, None)
        if individual in self._queued:
            self._queued.discard(individual)
            self._pending.remove(individual)
        if individual in self._checks:
            self._checks.remove(individual)
        return ACCEPTED

    def _judge(self, generation: int, individual: int, worker: str, attempt: int) -> str:
        if generation != self.generation:
            return STALE
        if not 0 <= individual < self._count:
            return OUT_OF_RANGE
        if individual in self._done or worker in self._exclude.get(individual, ()):
            return DUPLICATE  # an answer of a worker whose answer to it is being checked is no check
        if (individual, worker, attempt) not in self._issued:
            return UNASSIGNED
        return ACCEPTED
