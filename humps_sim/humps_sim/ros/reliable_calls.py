"""Service calls and action goals that a lost reply neither hangs nor misleads.

A DDS service reply (and an action's goal response is one) is lost when the
server's reply writer has not yet matched the client's new reader: the
client sees the server as ready (its own side matched) a moment before the
server can answer it.  Under load that moment can be seconds, and a client
that waits on the first reply then hangs, or reads the missing reply as a
rejection.

``send_goal`` sends the goal again under the same goal id when no answer
came within ``resend_after_s``.  The server accepts the first copy that
reaches it and rejects any later one as a duplicate id, so a rejection
after a resend is ambiguous; the goal's result service resolves it: for a
goal it does not know, the server answers at once with STATUS_UNKNOWN, for a
running one it answers only when the goal ends.
"""

from __future__ import annotations

import time
import uuid

from humps_sim.core.errors import HumpsError


def call_service(client, request, spin_until, timeout_s: float, resend_after_s: float = 5.0):
    """The response of an idempotent service (sent again while unanswered), or None.

    Only for services where answering a request twice does no harm
    (EvaluateDesign, SetParameters): a resend is a second request.
    """
    deadline = time.monotonic() + timeout_s
    calls = []
    while time.monotonic() < deadline or not calls:
        calls.append(client.call_async(request))
        remaining = deadline - time.monotonic()
        if spin_until(lambda: any(f.done() for f in calls),
                      max(0.0, min(resend_after_s, remaining))):
            return next(f.result() for f in calls if f.done())
    return None


class GoalNotAccepted(HumpsError):
    """The server rejected the goal, or never answered."""


def send_goal(client, goal, spin_until, feedback_callback=None, wait_s: float = 20.0,
              resend_after_s: float = 3.0, probe_s: float = 2.0):
    """Send ``goal`` on ``client`` (an rclpy ActionClient) and return its accepted handle.

    ``spin_until(predicate, timeout_s) -> bool`` waits (spinning the client's
    node where the caller does not spin it elsewhere) until ``predicate()``
    or the timeout.  Raises GoalNotAccepted when the server rejects the goal
    or gives no answer within ``wait_s``.
    """
    from action_msgs.msg import GoalStatus
    from rclpy.action.client import ClientGoalHandle
    from unique_identifier_msgs.msg import UUID

    goal_id = UUID(uuid=list(uuid.uuid4().bytes))
    deadline = time.monotonic() + wait_s
    sent = []
    while True:
        sent.append(client.send_goal_async(goal, feedback_callback=feedback_callback,
                                           goal_uuid=goal_id))
        remaining = deadline - time.monotonic()
        spin_until(lambda: any(f.done() for f in sent), max(0.0, min(resend_after_s, remaining)))
        answers = [f.result() for f in sent if f.done() and f.result() is not None]
        for handle in answers:
            if handle.accepted:
                return handle
        if answers:
            if len(sent) == 1:
                raise GoalNotAccepted("the server rejected the goal")
            # A copy was rejected: as a duplicate of an accepted first copy,
            # or because the goal itself is refused.  Ask for its result.
            probe = ClientGoalHandle(client, goal_id, answers[0])
            result = probe.get_result_async()
            spin_until(result.done, probe_s)
            if result.done() and result.result().status == GoalStatus.STATUS_UNKNOWN:
                raise GoalNotAccepted("the server rejected the goal")
            return _AcceptedHandle(probe)
        if time.monotonic() >= deadline:
            raise GoalNotAccepted(f"the server did not answer the goal within {wait_s:g} s "
                                  f"({len(sent)} sends)")


class _AcceptedHandle:
    """A goal handle made from the goal id, for a goal the server accepted under it."""

    def __init__(self, handle):
        self._handle = handle

    accepted = True

    @property
    def goal_id(self):
        return self._handle.goal_id

    def get_result_async(self):
        return self._handle.get_result_async()

    def cancel_goal_async(self):
        return self._handle.cancel_goal_async()
