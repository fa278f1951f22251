"""solvers/solve.py's context(): the limits of one call. A time limit and a deadline given
together (the designer passes both) end at whichever comes first; neither is dropped."""

from __future__ import annotations

import threading

import pytest

from cpo.core.errors import InputError
from cpo.core.timing import Deadline
from cpo.solvers.solve import context


def test_a_time_limit_alone_and_a_deadline_alone():
    assert context(5.0).deadline.limit == 5.0 and context().deadline.limit is None
    given = Deadline.of(600.0)
    assert context(deadline=given).deadline is given
    with pytest.raises(InputError, match="time_limit must be positive"):
        context(0.0)


def test_with_both_the_earlier_end_holds_and_the_stop_event_is_kept():
    stop = threading.Event()
    ctx = context(5.0, deadline=Deadline(600.0, stop=stop))
    assert ctx.deadline.limit == 5.0 and ctx.deadline.user_limit == 5.0  # the tighter limit, recorded
    assert ctx.deadline.stop is stop
    stop.set()
    assert ctx.deadline.expired()  # the designer's stop button still stops it
    tight = Deadline(2.0)
    assert context(600.0, deadline=tight).deadline is tight  # the deadline ends first: kept as it is
    unlimited = Deadline(None)
    assert context(7.0, deadline=unlimited).deadline.limit == 7.0
