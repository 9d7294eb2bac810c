"""A short fuzz of the whole API from its OpenAPI schema (schemathesis): no answer is a 500."""

import pytest

from tests.service.serving import TOKEN

schemathesis = pytest.importorskip("schemathesis", reason="schemathesis (the dev extra) is "
                                   "not installed")
from hypothesis import HealthCheck, given, settings  # noqa: E402

AUTH = {"Authorization": f"Bearer {TOKEN}"}


def test_no_request_the_schema_allows_or_breaks_is_answered_with_a_server_error(served):
    # schemathesis' own pytest plugin (from_fixture) fails on pytest 9 ('_nodeid'): its
    # strategies are driven by hypothesis directly, a few examples an operation
    api = schemathesis.openapi.from_url(f"{served.url}/openapi.json")
    operations = [result.ok() for result in api.get_all_operations()]
    assert {"POST /v1/check", "POST /v1/reconstruct", "POST /v1/jobs"} <= {
        op.label for op in operations}
    for operation in operations:
        @given(case=operation.as_strategy())
        @settings(max_examples=5, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        def answered(case):
            response = case.call(headers=AUTH, timeout=60)
            assert response.status_code < 500, (case.method, case.path, case.body,
                                                response.text[:500])
        answered()
