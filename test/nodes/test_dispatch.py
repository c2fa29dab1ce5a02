"""The dispatcher's rules, without a ROS graph."""

from npc_ga.nodes.dispatch import ACCEPTED, DUPLICATE, OUT_OF_RANGE, STALE, UNASSIGNED, Dispatcher


def make(count=10, in_flight=3, timeout=3.0, deadline=60.0):
    d = Dispatcher(in_flight, timeout, deadline)
    d.start_generation(0, count)
    return d


def ready(d, name, now=0.0, capacity=8):
    d.heartbeat(name, capacity, now)
    d.set_ready(name, True)


def test_no_worker_no_assignment():
    d = make()
    assert d.assign(0.0) == []


def test_flow_control_limits_in_flight_per_worker():
    d = make(count=20, in_flight=3)
    ready(d, "a")
    ready(d, "b")
    out = d.assign(0.0)
    assert len(out) == 6
    assert sorted(a.individual for a in out) == list(range(6))
    assert {a.worker for a in out} == {"a", "b"}
    assert d.assign(0.0) == []  # all slots full


def test_worker_capacity_below_limit_is_respected():
    d = make(count=20, in_flight=5)
    ready(d, "a", capacity=2)
    assert len(d.assign(0.0)) == 2


def test_unready_worker_gets_nothing():
    d = make()
    d.heartbeat("a", 3, 0.0)
    assert d.assign(0.0) == []


def test_results_free_slots_and_complete_generation():
    d = make(count=4, in_flight=2)
    ready(d, "a")
    sent = d.assign(0.0)
    for a in sent:
        assert d.accept(0, a.individual, a.worker, a.attempt) == ACCEPTED
    sent = d.assign(0.0)
    assert [a.individual for a in sent] == [2, 3]
    for a in sent:
        d.accept(0, a.individual, a.worker, a.attempt)
    assert d.done and d.results == 4


def test_drops_duplicate_stale_unassigned_and_out_of_range():
    d = make(count=4)
    ready(d, "a")
    a = d.assign(0.0)[0]
    assert d.accept(0, a.individual, "a", a.attempt) == ACCEPTED
    assert d.accept(0, a.individual, "a", a.attempt) == DUPLICATE
    assert d.accept(1, 1, "a", 0) == STALE
    assert d.accept(0, 1, "intruder", 0) == UNASSIGNED
    assert d.accept(0, 1, "a", 7) == UNASSIGNED
    assert d.accept(0, 99, "a", 0) == OUT_OF_RANGE
    assert d.dropped == 5
    assert not d.done


def test_silent_worker_genomes_go_elsewhere():
    d = make(count=6, in_flight=3, timeout=3.0)
    ready(d, "a", now=0.0)
    first = d.assign(0.0)
    assert {x.worker for x in first} == {"a"}
    ready(d, "b", now=3.5)
    requeued = d.expire(3.5)  # a is silent for 3.5 s > 3 s
    assert sorted(requeued) == [0, 1, 2]
    assert "a" not in d.workers
    again = d.assign(3.5)
    assert [x.individual for x in again] == [0, 1, 2]
    assert all(x.worker == "b" and x.attempt == 1 for x in again)
    assert d.resent == 3


def test_a_worker_restarted_under_its_old_name_gets_its_lost_genomes_again_at_once():
    d = make(count=5, in_flight=3, timeout=10.0, deadline=60.0)
    d.heartbeat("a", 8, 0.0, ("host", 100))
    d.set_ready("a", True)
    assert [x.individual for x in d.assign(0.0)] == [0, 1, 2]
    assert d.accept(0, 0, "a", 0) == ACCEPTED
    d.heartbeat("a", 8, 1.0, ("host", 100))  # the same process: nothing is lost
    assert d.resent == 0
    assert [x.individual for x in d.assign(1.0)] == [3]
    d.heartbeat("a", 8, 2.0, ("host", 200))  # a new process under the old name, well within the timeout
    assert d.resent == 3
    again = d.assign(2.0)
    assert [(x.individual, x.attempt) for x in again] == [(1, 1), (2, 1), (3, 1)]
    assert d.accept(0, 1, "a", 0) == ACCEPTED  # an answer of the old process still counts, once
    assert d.accept(0, 1, "a", 1) == DUPLICATE


def test_genomes_an_idle_worker_does_not_hold_are_sent_again_after_the_timeout():
    d = make(count=4, in_flight=3, timeout=3.0, deadline=60.0)
    ready(d, "a", now=0.0)
    ready(d, "b", now=0.0)
    assert [(x.individual, x.worker) for x in d.assign(0.0)] == [(0, "a"), (2, "a"), (1, "b"), (3, "b")]
    d.heartbeat("a", 8, 2.0, idle=True)  # idle, but the genomes may still be on their way
    d.heartbeat("b", 8, 3.5)  # busy: it holds them
    assert d.resent == 0
    assert d.accept(0, 0, "a", 0) == ACCEPTED
    d.heartbeat("a", 8, 3.5, idle=True)  # idle with nothing queued: it skipped 2 (a forged revocation?)
    assert d.resent == 1
    ready(d, "b", now=3.5)
    assert d.accept(0, 1, "b", 0) == ACCEPTED
    # a new attempt, which a revocation of the first does not cover
    assert [(x.individual, x.worker, x.attempt) for x in d.assign(3.5)] == [(2, "a", 1)]
    assert d.accept(0, 2, "a", 0) == ACCEPTED  # a late answer of the first attempt still counts, once
    assert d.accept(0, 2, "a", 1) == DUPLICATE


def test_late_answer_of_a_resent_genome_still_counts_once():
    d = make(count=2, in_flight=2, timeout=3.0)
    ready(d, "a", now=0.0)
    old = d.assign(0.0)
    ready(d, "b", now=4.0)
    d.expire(4.0)
    new = d.assign(4.0)
    # The slow worker answers after all: first answer wins, the re-send's is a duplicate.
    assert d.accept(0, old[0].individual, "a", old[0].attempt) == ACCEPTED
    assert d.accept(0, new[0].individual, "b", new[0].attempt) == DUPLICATE


def test_deadline_requeues_overdue_genome():
    d = make(count=1, in_flight=1, timeout=100.0, deadline=5.0)
    ready(d, "a", now=0.0)
    d.assign(0.0)
    d.heartbeat("a", 3, 6.0)
    assert d.expire(6.0) == [0]
    assert d.assign(6.0)[0].attempt == 1


def test_new_generation_forgets_old_assignments():
    d = make(count=2)
    ready(d, "a")
    a = d.assign(0.0)[0]
    d.start_generation(1, 2)
    assert d.accept(0, a.individual, "a", a.attempt) == STALE
    assert d.accept(1, a.individual, "a", a.attempt) == UNASSIGNED


def test_given_order_is_the_send_order_and_survives_requeue():
    d = Dispatcher(2, 3.0, 60.0)
    d.start_generation(0, 4, order=[3, 1, 0, 2])
    ready(d, "a", now=0.0)
    assert [x.individual for x in d.assign(0.0)] == [3, 1]
    ready(d, "b", now=3.5)
    d.expire(3.5)
    assert [x.individual for x in d.assign(3.5)] == [3, 1]


def test_order_must_be_a_permutation():
    d = Dispatcher(2, 3.0, 60.0)
    import pytest

    with pytest.raises(ValueError, match="permutation"):
        d.start_generation(0, 3, order=[0, 0, 1])


def test_batches_wait_for_room_for_a_whole_batch():
    d = Dispatcher(8, 3.0, 60.0, batch_size=4)
    d.start_generation(0, 40)
    ready(d, "a")
    first = d.assign(0.0)
    assert len(first) == 8  # the whole window, two batches
    for x in first[:3]:
        d.accept(0, x.individual, "a", x.attempt)
    assert d.assign(0.0) == []  # 3 free slots: less than a batch
    d.accept(0, first[3].individual, "a", first[3].attempt)
    assert len(d.assign(0.0)) == 4


def test_tail_of_a_generation_is_shared_not_batched():
    d = Dispatcher(8, 3.0, 60.0, batch_size=4)
    d.start_generation(0, 18)
    ready(d, "a")
    ready(d, "b")
    d.assign(0.0)  # 8 each, 2 left
    done = [x for x in d.workers["a"].in_flight.items()][:1]
    for individual, (attempt, _) in done:
        d.accept(0, individual, "a", attempt)
    # One free slot at a, two genomes left for two workers: a's share (1) is enough.
    tail = d.assign(0.0)
    assert [x.worker for x in tail] == ["a"] and len(tail) == 1


def test_idle_worker_takes_over_the_last_sent_genomes_and_first_answer_wins():
    d = Dispatcher(8, 3.0, 60.0, batch_size=4)
    d.start_generation(0, 10)
    ready(d, "a")
    ready(d, "b")
    sent = d.assign(0.0)  # 5 each: the queue is empty
    mine = [x for x in sent if x.worker == "a"]
    for x in mine:
        d.accept(0, x.individual, "a", x.attempt)
    b_order = [x.individual for x in sent if x.worker == "b"]
    assert d.take_revocations() == {}
    stolen = d.assign(0.0)
    assert [x.worker for x in stolen] == ["a", "a"]  # half of b's 5
    assert [x.individual for x in stolen] == b_order[::-1][:2]  # b's last sent first
    assert all(x.attempt == 1 for x in stolen) and d.stolen == 2
    # moved, not copied: b is told to skip them, and no longer owes them
    assert d.take_revocations() == {"b": [(x.individual, 0) for x in stolen]}
    assert d.take_revocations() == {}
    assert sorted(d.workers["b"].in_flight) == sorted(b_order[:3])
    assert d.assign(0.0) == []  # a is busy again, and nothing is stolen twice
    first, second = stolen
    assert d.accept(0, first.individual, "a", first.attempt) == ACCEPTED
    assert d.accept(0, first.individual, "b", 0) == DUPLICATE
    # b began one before its revocation came: its answer is an issued one, and may come first
    assert d.accept(0, second.individual, "b", 0) == ACCEPTED
    assert d.accept(0, second.individual, "a", second.attempt) == DUPLICATE


def test_a_moved_genome_goes_elsewhere_again_when_its_new_worker_falls_silent():
    d = Dispatcher(8, 3.0, 60.0, batch_size=4)
    d.start_generation(0, 4)
    ready(d, "a")
    ready(d, "b")
    sent = d.assign(0.0)
    for x in sent:
        if x.worker == "a":
            d.accept(0, x.individual, "a", x.attempt)
    (moved,) = d.assign(0.0)
    assert moved.worker == "a"
    d.heartbeat("b", 8, 2.5)
    assert d.expire(3.5) == [moved.individual]  # a went silent
    again = d.assign(3.5)
    assert [(x.individual, x.worker, x.attempt) for x in again] == [(moved.individual, "b", 2)]


def test_no_stealing_while_genomes_are_queued():
    d = Dispatcher(2, 3.0, 60.0)
    d.start_generation(0, 10)
    ready(d, "a")
    ready(d, "b", capacity=2)
    d.assign(0.0)
    for individual in list(d.workers["a"].in_flight):
        d.accept(0, individual, "a", 0)
    assert {x.worker for x in d.assign(0.0)} == {"a"}
    assert d.stolen == 0


def test_each_idle_worker_takes_from_the_then_busiest_and_answers_cost_no_scan():
    d = Dispatcher(8, 3.0, 60.0, batch_size=2)
    d.start_generation(0, 14)
    for name in ("a", "b", "c", "d"):
        ready(d, name)
    d.assign(0.0)  # round robin: a, b get 4 each; c, d get 3 each
    sizes = {n: len(s.in_flight) for n, s in d.workers.items()}
    assert sizes == {"a": 4, "b": 4, "c": 3, "d": 3}
    for name in ("c", "d"):  # c and d finish: both idle
        for individual, (attempt, _) in list(d.workers[name].in_flight.items()):
            assert d.accept(0, individual, name, attempt) == ACCEPTED
    moved = d.assign(0.0)
    # c takes 2 of a's (the first of the busiest), then d takes 2 of b's (now the busiest)
    assert [(x.worker, x.attempt) for x in moved] == [("c", 1), ("c", 1), ("d", 1), ("d", 1)]
    revoked = d.take_revocations()
    assert sorted(revoked) == ["a", "b"] and all(len(v) == 2 for v in revoked.values())
    assert {n: len(s.in_flight) for n, s in d.workers.items()} == {"a": 2, "b": 2, "c": 2, "d": 2}
    # a moved genome answered by its new worker leaves no copy in flight anywhere
    first = moved[0]
    assert d.accept(0, first.individual, "c", 1) == ACCEPTED
    assert all(first.individual not in s.in_flight for s in d.workers.values())


def test_a_check_goes_to_another_worker_and_the_task_waits_for_it():
    d = make(count=3, in_flight=4)
    ready(d, "a")
    ready(d, "b", capacity=1)
    sent = {x.individual: x for x in d.assign(0.0)}
    first = sent[0]
    assert d.accept(0, 0, first.worker, first.attempt) == ACCEPTED
    claimer = first.worker
    d.check(0, {claimer})
    assert not d.done and d.results == 0
    # the claimer's second answer to it is no check
    assert d.accept(0, 0, claimer, first.attempt) == DUPLICATE
    for x in sent.values():
        if x.individual != 0:
            assert d.accept(0, x.individual, x.worker, x.attempt) == ACCEPTED
    out = d.assign(1.0)
    assert [(x.individual, x.worker) for x in out] == [(0, "b" if claimer == "a" else "a")]
    assert out[0].attempt == first.attempt + 1
    assert not d.done
    assert d.accept(0, 0, out[0].worker, out[0].attempt) == ACCEPTED
    assert d.done


def test_a_check_no_live_worker_may_take_is_unservable_and_can_be_withdrawn():
    d = make(count=1)
    ready(d, "a")
    (x,) = d.assign(0.0)
    d.accept(0, 0, "a", x.attempt)
    d.check(0, {"a"})
    assert d.assign(0.5) == []  # only the claimer is alive: it never gets its own check
    assert d.unservable(0.5) == [0]
    ready(d, "b", now=0.6)
    assert d.unservable(0.6) == []
    d.withdraw(0)
    assert d.done and d.assign(0.7) == []


def test_a_check_is_never_moved_at_a_tail_and_goes_back_to_the_checks_when_its_worker_goes():
    d = make(count=2, in_flight=4, timeout=3.0)
    ready(d, "a")
    ready(d, "b")
    sent = d.assign(0.0)
    for x in sent:
        d.accept(0, x.individual, x.worker, x.attempt)
    d.check(0, {"a"})
    d.check(1, {"a"})
    out = d.assign(0.1)
    assert sorted((x.individual, x.worker) for x in out) == [(0, "b"), (1, "b")]
    ready(d, "c", now=0.2)
    assert d.assign(0.2) == []  # c is idle, b holds two: checks stay where they are
    d.heartbeat("a", 8, 10.0)
    d.heartbeat("c", 8, 10.0)
    assert sorted(d.expire(10.0)) == [0, 1]  # b went silent: its checks are queued again
    assert sorted(x.worker for x in d.assign(10.0)) == ["c", "c"]


def test_accept_batch_judges_and_leaves_the_dispatcher_as_accept_one_by_one():
    """Two dispatchers fed the same heartbeats, sends, expiries, checks and answers (the
    workers' own, late, re-sent, repeated, stale and forged), one judging each batch with
    accept_batch, the other with accept alone, give the same verdicts and stay in the same state."""
    import random

    rng = random.Random(7)
    accepted = dropped = 0
    for trial in range(300):
        size = rng.choice((1, 2, 4))
        a, b = (Dispatcher(4, 3.0, 5.0, batch_size=size) for _ in range(2))
        count, now, generation, history = rng.randint(1, 30), 0.0, 0, []
        for d in (a, b):
            d.start_generation(generation, count)
        for step in range(80):
            now += rng.choice((0.0, 0.5, 2.0))
            op = rng.random()
            if op < 0.15:
                name, capacity = rng.choice("wxyz"), rng.randint(1, 6)
                for d in (a, b):
                    ready(d, name, now, capacity=capacity)
            elif op < 0.2:
                assert a.expire(now) == b.expire(now)
            elif op < 0.25 and a.results:
                task, exclude = rng.randrange(count), {rng.choice("wxyz")}
                for d in (a, b):
                    d.check(task, exclude)
            elif op < 0.3 and a.done:
                generation, history = generation + 1, []
                count = rng.randint(1, 30)
                for d in (a, b):
                    d.start_generation(generation, count)
            sent = []
            if rng.random() < 0.7:  # now and then, queued tasks wait
                sent = a.assign(now)
                assert sent == b.assign(now)
            assert a.take_revocations() == b.take_revocations()
            history += sent
            # answer part of what one worker holds, in any order, with now and then a bad one
            workers = sorted({s.worker for s in history})  # a worker since gone answers late too
            if not workers:
                continue
            worker = rng.choice(workers)
            held = [(i, att) for i, (att, _t) in a.workers.get(worker, WorkerSlotLike).in_flight.items()]
            batch = rng.sample(held, rng.randint(0, len(held)))
            # and late answers: of tasks since queued again, re-sent or moved elsewhere
            late = [
                (s.individual, s.attempt)
                for s in history
                if s.worker == worker and (s.individual, s.attempt) not in batch
            ]
            batch += rng.sample(late, min(len(late), rng.choice((0, 0, 1, 2))))
            if rng.random() < 0.2:
                batch.append(
                    rng.choice([(rng.randrange(count + 2), 0), (rng.randrange(count), 1)] + (batch[:1] or [(0, 0)]))
                )
            answer_generation = generation if rng.random() > 0.05 else generation - 1
            tasks, attempts = [t for t, _ in batch], [att for _, att in batch]
            got = a.accept_batch(answer_generation, tasks, worker, attempts)
            assert got == [b.accept(answer_generation, t, worker, att) for t, att in batch]
            accepted += got.count(ACCEPTED)
            dropped += len(got) - got.count(ACCEPTED)
            assert vars(a) == vars(b), (trial, step)
    assert accepted > 1000 and dropped > 100


class WorkerSlotLike:
    in_flight: dict = {}


def test_a_straggler_gets_a_backup_on_an_idle_worker_long_before_the_timeout():
    """Defect: a worker starved of CPU kept its one genome until worker_timeout (15 s) every generation.
    Once its genome is late (twice the generation's typical answer time, and at least 1 s) and a worker
    is idle, a copy goes to that worker; whichever answer comes first counts."""
    d = Dispatcher(2, 15.0, 60.0)
    d.start_generation(0, 4)
    ready(d, "slow")
    ready(d, "fast")
    sent = d.assign(0.0)  # 2 each
    slow = [x for x in sent if x.worker == "slow"]
    for x in sent:
        if x.worker == "fast":
            assert d.accept(0, x.individual, "fast", x.attempt, now=0.5) == ACCEPTED  # typical: 0.5 s
    assert d.accept(0, slow[0].individual, "slow", slow[0].attempt, now=0.5) == ACCEPTED
    for t in (0.5, 0.9):  # not late yet: 1 s at least
        d.heartbeat("slow", 8, t)
        d.heartbeat("fast", 8, t)
        assert d.assign(t) == []
    d.heartbeat("slow", 8, 1.2)
    d.heartbeat("fast", 8, 1.2)
    backup = d.assign(1.2)
    assert [(x.individual, x.worker, x.attempt) for x in backup] == [(slow[1].individual, "fast", 1)]
    assert d.take_revocations() == {}  # a copy, not a move: the slow worker may still answer first
    assert d.assign(1.3) == []  # one backup per genome
    assert d.accept(0, slow[1].individual, "fast", 1, now=1.4) == ACCEPTED
    assert d.accept(0, slow[1].individual, "slow", slow[1].attempt, now=2.0) == DUPLICATE
    assert d.done and d.resent == 0
