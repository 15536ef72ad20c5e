"""The optimiser's error codes on its action and its service, checked against the messages.

``core.search.ErrorCode`` names why a search or an evaluation failed; the
OptimiseHump result and the EvaluateDesign response carry it as their
``error_code`` constants.  The two are compared when this module is
imported (by the optimiser node), so an enum and a message that disagree
stop the node at its start rather than send a wrong code.
"""

from __future__ import annotations

from humps_msgs.action import OptimiseHump
from humps_msgs.srv import EvaluateDesign
from humps_optimiser.core.search import ErrorCode


def _checked(message_class, codes) -> frozenset:
    """``codes``, each verified to be a constant of ``message_class`` with the same value."""
    for code in codes:
        defined = getattr(message_class, code.name, None)
        if defined != code.value:
            raise ImportError(f"{message_class.__name__}.{code.name} is {defined!r}, but "
                              f"ErrorCode.{code.name} is {code.value}: the enum and the "
                              "message disagree")
    return frozenset(codes)


ACTION_CODES = _checked(OptimiseHump.Result, ErrorCode)
SERVICE_CODES = _checked(EvaluateDesign.Response, (
    ErrorCode.NONE, ErrorCode.INVALID_DESIGN, ErrorCode.INVALID_SPEEDS,
    ErrorCode.PIPELINE_TIMEOUT, ErrorCode.RUN_FAILED))


def action_code(code: ErrorCode) -> int:
    """The OptimiseHump result's error_code of ``code`` (the action has every code)."""
    return int(code)


def service_code(code: ErrorCode) -> int:
    """The EvaluateDesign response's error_code of ``code``: the service has no
    CANCELLED, INVALID_SETTINGS or INFEASIBLE, so those are a failed run."""
    return int(code if code in SERVICE_CODES else ErrorCode.RUN_FAILED)
