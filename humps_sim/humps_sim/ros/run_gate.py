"""The road node's count of the runs inside the pipeline, ROS-free (no locks: the node holds one).

The gate lets at most ``max_in_flight`` runs into the pipeline: released and not yet
answered.  A run lost inside the pipeline (a stage restarted, a link dropped) must not keep
its place.  The stages keep the order of the runs (one writer and one reader per link,
reliable, each stage one message at a time), so the answer to a run says that every run
released before it and still unanswered is lost: their places come back at once.  When no
answer at all has come for ``quiet_before_lost_s``, the oldest run's place comes back, one at
a time, so a pipeline that has stopped answering takes at most one more run per period, never
a burst; the run released then, once answered, frees the others by the order.
"""

from __future__ import annotations

import collections

QUIET_BEFORE_LOST_S = 10.0


class RunsInFlight:
    """Released runs in the order released; times are ``time.monotonic()`` seconds."""

    def __init__(self, max_in_flight: int, quiet_before_lost_s: float = QUIET_BEFORE_LOST_S,
                 now: float = 0.0):
        self.max_in_flight = int(max_in_flight)
        self.quiet_before_lost_s = float(quiet_before_lost_s)
        # (run id, release time); ids may repeat: a program may send the same id twice.
        self._released: collections.deque = collections.deque()
        self._last_answer = now

    def __len__(self) -> int:
        return len(self._released)

    def room(self) -> bool:
        return len(self._released) < self.max_in_flight

    def release(self, run_id: int, now: float) -> None:
        self._released.append((run_id, now))

    def answered(self, run_id: int, now: float) -> list[int] | None:
        """Take the answer to ``run_id``: None if it is not a run released here (another
        program's, or answered already), else the ids of the earlier runs now known lost."""
        position = next((i for i, (released, _) in enumerate(self._released)
                         if released == run_id), None)
        if position is None:
            return None
        self._last_answer = now
        lost = [self._released.popleft()[0] for _ in range(position)]
        self._released.popleft()
        return lost

    def give_back_if_quiet(self, now: float) -> int | None:
        """The oldest run's id if the gate is full and no answer came for the quiet period
        (its place is given back), else None."""
        if not self._released or self.room():
            return None
        run_id, released_at = self._released[0]
        if now - max(self._last_answer, released_at) < self.quiet_before_lost_s:
            return None
        self._released.popleft()
        self._last_answer = now
        return run_id
