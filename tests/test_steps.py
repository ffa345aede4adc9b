"""The drivers of the one protocol for long work (core/steps.py): a generator's records
handed on, turned into others or stopped, its result returned, and the generator closed
(its ``finally`` run) however the drive ends."""

import pytest

from camplan.core.steps import mapped, run, until


def _job(n, closed):
    try:
        yield from range(n)
        return "done"
    finally:
        closed.append(True)


def test_run_hands_on_every_record_and_returns_the_result():
    seen, closed = [], []
    assert run(_job(4, closed), seen.append) == "done"
    assert seen == [0, 1, 2, 3] and closed == [True]
    assert run(_job(2, [])) == "done"


def test_run_closes_the_job_when_the_callback_fails():
    closed = []

    def fail(p):
        if p == 1:
            raise BrokenPipeError

    with pytest.raises(BrokenPipeError):
        run(_job(4, closed), fail)
    assert closed == [True]


def test_mapped_turns_records_into_others_drops_none_and_returns_the_result():
    closed = []
    gen = mapped(_job(5, closed), lambda p: None if p % 2 else 10 * p)
    assert run(gen, lambda q: None) == "done"
    assert list(mapped(_job(5, []), lambda p: None if p % 2 else 10 * p)) == [0, 20, 40]
    assert closed == [True]


def test_mapped_closed_early_closes_the_job():
    closed = []
    gen = mapped(_job(5, closed), lambda p: p)
    assert next(gen) == 0
    gen.close()
    assert closed == [True]


def test_until_stops_after_the_record_that_meets_the_condition_and_closes_the_job():
    closed, seen = [], []
    got = run(until(_job(10, closed), lambda: len(seen) >= 3), seen.append)
    assert got == (True, None) and seen == [0, 1, 2] and closed == [True]
    assert run(until(_job(3, []), lambda: False)) == (False, "done")
