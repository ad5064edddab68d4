"""A tab's background job: a Cancel that comes as the job starts stops it, and waiting finds the job
being started."""

from __future__ import annotations

import threading

from app.search.background import BackgroundJob


def test_a_cancel_while_the_job_is_being_prepared_reaches_it():
    """`prepare` enables the Cancel button; a click on it before `prepare` returns (a fast page, a
    busy server) was cleared as the job started, and the job ran on. The job now sees it."""
    job = BackgroundJob("test-job")
    seen: list[bool] = []

    def prepare() -> tuple:
        job.cancel.set()  # (the Cancel button's handler, on another thread, at this moment)
        return ()

    assert job.start(prepare, lambda stop: seen.append(job.cancel.is_set()))
    job.wait(5.0)
    assert seen == [True]


def test_waiting_finds_the_job_that_is_being_started():
    """A wait that begins while `start` holds its lock waits for that job, not for the one before."""
    job = BackgroundJob("test-job")
    release, inside = threading.Event(), threading.Event()
    done: list[str] = []

    def prepare() -> tuple:
        inside.set()
        release.wait(5.0)
        return ()

    starter = threading.Thread(target=job.start, args=(prepare, lambda stop: done.append("work")))
    starter.start()
    assert inside.wait(5.0)
    waiter = threading.Thread(target=lambda: (job.wait(5.0), done.append("waited")))
    waiter.start()
    release.set()
    waiter.join(10.0)
    starter.join(10.0)
    assert done == ["work", "waited"]
