"""The road node's count of runs in flight gives a lost run's place back in seconds, never a
burst while answers come (humps_sim.ros.run_gate; ROS-free, times given explicitly)."""

import random

from humps_sim.ros.run_gate import RunsInFlight


def full_gate(n=4, quiet=10.0):
    gate = RunsInFlight(n, quiet, now=0.0)
    for run_id in range(1, n + 1):
        gate.release(run_id, now=float(run_id) * 0.01)
    assert not gate.room()
    return gate


def test_an_answer_frees_its_place_and_the_places_of_every_earlier_unanswered_run():
    gate = full_gate()
    assert gate.answered(3, now=1.0) == [1, 2]      # 1 and 2 were lost inside the pipeline
    assert len(gate) == 1 and gate.room()
    assert gate.answered(4, now=1.1) == []
    assert len(gate) == 0


def test_an_answer_to_a_run_it_never_released_changes_nothing():
    gate = full_gate()
    assert gate.answered(99, now=1.0) is None
    assert len(gate) == 4
    assert gate.answered(1, now=1.0) == []
    assert gate.answered(1, now=1.0) is None        # answered already


def test_a_repeated_id_is_matched_to_its_earliest_release():
    gate = RunsInFlight(3, now=0.0)
    for run_id in (7, 8, 7):
        gate.release(run_id, now=0.0)
    assert gate.answered(7, now=0.1) == []
    assert gate.answered(7, now=0.2) == [8]
    assert len(gate) == 0


def test_with_no_answer_for_the_quiet_period_the_oldest_place_comes_back_one_at_a_time():
    gate = full_gate(quiet=10.0)
    assert gate.give_back_if_quiet(now=9.9) is None
    assert gate.give_back_if_quiet(now=10.1) == 1
    # The gate has room now: nothing more is given back until it is full again.
    assert gate.give_back_if_quiet(now=10.2) is None
    gate.release(5, now=10.2)
    # The period counts from the last place given back: no burst.
    assert gate.give_back_if_quiet(now=15.0) is None
    assert gate.give_back_if_quiet(now=20.2) == 2


def test_a_recent_answer_keeps_every_place():
    gate = full_gate(quiet=10.0)
    gate.answered(1, now=50.0)
    gate.release(5, now=50.0)
    assert gate.give_back_if_quiet(now=59.0) is None
    assert gate.give_back_if_quiet(now=60.5) == 2


def test_while_answers_come_never_more_than_the_limit_are_inside():
    """Random releases, answers in order and losses: the count of runs actually inside (released,
    neither answered nor lost in the pipeline) never exceeds the limit while answers come."""
    rng = random.Random(7)
    limit = 5
    gate = RunsInFlight(limit, quiet_before_lost_s=10.0, now=0.0)
    inside = []        # the pipeline: runs in order, some of which it will lose
    next_id, now = 1, 0.0
    for _ in range(5000):
        now += 0.01
        if gate.room():
            gate.release(next_id, now)
            inside.append(next_id)
            next_id += 1
        elif inside:
            run_id = inside.pop(0)
            if rng.random() < 0.2:
                continue                          # lost inside the pipeline
            gate.answered(run_id, now)
        assert len(inside) <= limit
        assert gate.give_back_if_quiet(now) is None   # answers keep coming
