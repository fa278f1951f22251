"""How a run stopped and how good its solution is, kept apart (termination and
solution_status), with the compatible status; old Result files still load; a deadline's
stop signal."""

from __future__ import annotations

import threading
import time

from toys import tiny

import cpo
from cpo.core.timing import Deadline
from cpo.solvers.result import (
    SCHEMA,
    Result,
    SolutionStatus,
    Status,
    Termination,
    solution_status_of,
    status_of,
    termination_of,
)


def test_a_termination_that_contradicts_the_status_gives_way():
    assert termination_of(Status.OPTIMAL, 0.0) == Termination.COMPLETED
    assert termination_of(Status.OPTIMAL, 1e-3) == Termination.GAP_REACHED
    assert termination_of(Status.OPTIMAL, 0.0, "time-limit") == Termination.TIME_LIMIT  # stopped, yet proven
    assert termination_of(Status.TIME_LIMIT, None, "work-limit") == Termination.WORK_LIMIT
    assert termination_of(Status.TIME_LIMIT, None, "completed") == Termination.TIME_LIMIT
    assert termination_of(Status.INFEASIBLE, None, "completed") == Termination.INFEASIBLE


def test_the_status_is_derived_from_the_termination_and_the_solution_status():
    T, S = Termination, SolutionStatus
    assert status_of(T.TIME_LIMIT, S.OPTIMAL) == Status.OPTIMAL  # stopped, yet proven
    assert status_of(T.INFEASIBLE, S.INFEASIBLE) == Status.INFEASIBLE
    assert status_of(T.ERROR, S.FEASIBLE) == Status.ERROR
    for limit in (T.TIME_LIMIT, T.WORK_LIMIT, T.NODE_LIMIT, T.INTERRUPTED):
        assert status_of(limit, S.FEASIBLE) == status_of(limit, S.NONE) == Status.TIME_LIMIT
    assert status_of(T.COMPLETED, S.FEASIBLE) == status_of(T.GAP_REACHED, S.FEASIBLE) == Status.FEASIBLE
    assert status_of(T.COMPLETED, S.NONE) == Status.ERROR  # ran to its end without a verified solution
    # every status a Result can carry is the one its two derive (termination_of keeps them in step)
    for status in Status:
        for reported in (None, *T):
            term = termination_of(status, 1e-3, reported)
            sol = SolutionStatus.NONE if status == Status.ERROR else solution_status_of(status, True, True)
            assert status_of(term, sol) == status, (status, reported, term)


def test_a_solution_that_fails_verification_is_an_error():
    inst = tiny([[0, 1], [1, 2], [2, 3]], 4)
    r = cpo.solve(inst, n=2, method="highs")
    bad = r.with_(status=Status.FEASIBLE, verified=False)
    assert (bad.solution_status, bad.status) == (SolutionStatus.NONE, Status.ERROR)


def test_results_carry_both_and_old_files_load(tmp_path):
    inst = tiny([[0, 1], [1, 2], [2, 3]], 4)
    r = cpo.solve(inst, n=2, method="highs")
    assert (r.status, r.termination, r.solution_status) == (
        Status.OPTIMAL,
        Termination.COMPLETED,
        SolutionStatus.OPTIMAL,
    )
    d = r.to_dict()
    assert d["schema"] == SCHEMA and d["termination"] == "completed" and d["solution_status"] == "optimal"
    old = {k: v for k, v in d.items() if k not in ("schema", "termination", "solution_status")}  # schema 1
    again = Result.from_dict(old)
    assert (again.termination, again.solution_status) == (Termination.COMPLETED, SolutionStatus.OPTIMAL)
    changed = r.with_(status=Status.FEASIBLE)
    assert changed.solution_status == SolutionStatus.FEASIBLE  # derived again, never stale


def test_no_solution_is_none_and_a_proof_of_infeasibility_is_infeasible():
    inst = tiny([[0], [1]], 3)  # point 2 is seen by no pose
    r = cpo.solve(inst, cpo.SetCover(), method="highs")
    assert r.extra["uncoverable_points"] == [2]
    assert r.solution_status in (SolutionStatus.OPTIMAL, SolutionStatus.FEASIBLE)
    none = r.with_(status=Status.TIME_LIMIT, objective=None, cameras=())
    assert none.solution_status == SolutionStatus.NONE and none.termination == Termination.TIME_LIMIT


def test_a_deadline_stops_when_its_event_is_set_and_so_do_its_parts():
    stop = threading.Event()
    d = Deadline(1e6, stop=stop)
    part = d.sub(10.0)
    assert not d.expired() and not part.expired() and part.remaining() > 9
    stop.set()
    assert d.expired() and part.expired() and d.remaining(floor=0.5) == 0.5 and d.sub(5).expired()
    assert Deadline(None, stop=stop).expired() and not Deadline(None).expired()


def test_a_commands_clock_starts_with_its_process():
    """`cpo` run as a program counts its time limit from the process's start (interpreter
    and imports included); read in a process that slept 1 s before asking."""
    import subprocess
    import sys

    code = (
        "import time; time.sleep(1.0); from cpo.core.timing import process_start as s; print(time.perf_counter() - s())"
    )
    age = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert 1.0 <= age <= 1.0 + 9.0  # at most PROCESS_AGE_CAP_S back
    from cpo.core.timing import PROCESS_AGE_CAP_S, process_start

    assert 0.0 <= time.perf_counter() - process_start() <= PROCESS_AGE_CAP_S + 1e-6  # this long-lived one: capped
