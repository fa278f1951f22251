"""The CBC backend runs CBC itself and stops it at the call's deadline (CBC's own limit is
not looked at inside its root LP)."""

import sys
import time

from cpo.core.timing import Deadline
from cpo.solvers.cbc_backend import _run, read_solution
from cpo.solvers.options import Context


def test_a_process_past_the_deadline_is_killed(tmp_path):
    ctx = Context(deadline=Deadline(0.2))
    t = time.perf_counter()
    killed = _run([sys.executable, "-c", "import time; time.sleep(60)"], str(tmp_path / "log"), ctx)
    assert killed and time.perf_counter() - t < 30  # killed at 0.2 + WATCHDOG_GRACE_S s, not after 60 s


def test_a_process_that_ends_is_not_killed(tmp_path):
    assert not _run([sys.executable, "-c", "print('done')"], str(tmp_path / "log"), Context(deadline=Deadline(None)))
    assert (tmp_path / "log").read_text().strip() == "done"


def test_the_solution_file_is_read_by_name(tmp_path):
    sol = tmp_path / "m.sol"
    sol.write_text(
        "Stopped on time - objective value 372.00000000\n"
        "      0 cover_0                  0                       0\n"
        "      0 x_0                      1                       0\n"
        "**    1 x_1                      0.5                     0\n"
    )
    head, x = read_solution(sol, ["x_0", "x_1", "y_0"])
    assert head.startswith("Stopped on time - objective") and list(x) == [1.0, 0.5, 0.0]
    assert read_solution(tmp_path / "missing.sol", ["x_0"]) == ("", None)
