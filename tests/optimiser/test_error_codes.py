"""The optimiser's error codes: an enum equal to the messages' constants, and a code
name that is not one fails where it is raised instead of passing as RUN_FAILED."""

import pytest

from humps_msgs.action import OptimiseHump
from humps_msgs.srv import EvaluateDesign
from humps_optimiser.core.search import ErrorCode, EvaluationError, error_code
from humps_optimiser.ros import error_codes


def test_every_code_is_the_action_result_constant_of_its_name():
    for code in ErrorCode:
        assert error_codes.action_code(code) == getattr(OptimiseHump.Result, code.name)


def test_the_service_answers_its_own_codes_and_run_failed_for_the_others():
    for name in ("NONE", "INVALID_DESIGN", "INVALID_SPEEDS", "PIPELINE_TIMEOUT", "RUN_FAILED"):
        assert error_codes.service_code(ErrorCode[name]) == getattr(EvaluateDesign.Response, name)
    for code in (ErrorCode.CANCELLED, ErrorCode.INVALID_SETTINGS, ErrorCode.INFEASIBLE):
        assert not hasattr(EvaluateDesign.Response, code.name)
        assert error_codes.service_code(code) == EvaluateDesign.Response.RUN_FAILED


def test_an_evaluation_error_takes_a_code_or_its_name():
    assert EvaluationError("gone", "PIPELINE_TIMEOUT").code is ErrorCode.PIPELINE_TIMEOUT
    assert EvaluationError("gone", ErrorCode.CANCELLED).code is ErrorCode.CANCELLED
    assert EvaluationError("failed").code is ErrorCode.RUN_FAILED


@pytest.mark.parametrize("bad", ["PIPELINE_TIMEOTU", "run_failed", "", 99, None])
def test_a_code_that_is_not_one_is_an_error_naming_the_codes(bad):
    with pytest.raises(ValueError, match=r"error code .* is invalid: allowed one of NONE, "
                                         r"INVALID_DESIGN, .*INFEASIBLE"):
        EvaluationError("gone", bad)
    with pytest.raises(ValueError, match="is invalid"):
        error_code(bad)


def test_a_message_that_disagrees_with_the_enum_stops_the_import():
    class Result:
        NONE, INVALID_DESIGN = 0, 2

    with pytest.raises(ImportError, match=r"Result.INVALID_DESIGN is 2, but "
                                          r"ErrorCode.INVALID_DESIGN is 1"):
        error_codes._checked(Result, (ErrorCode.NONE, ErrorCode.INVALID_DESIGN))
    with pytest.raises(ImportError, match="Result.RUN_FAILED is None"):
        error_codes._checked(Result, (ErrorCode.RUN_FAILED,))
