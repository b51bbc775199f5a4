import os

import pytest


def pytest_collection_modifyitems(config, items):
    if os.environ.get("SNAKEIK_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="slow: set SNAKEIK_SLOW=1 to run the full-size check")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


#: Skips that are allowed even when SNAKEIK_REQUIRE_ALL=1 (as `.ci/run` sets): full-size checks
#: (CI runs their quick variants) and the packaging tests, which `.ci/run` runs on the built wheel.
_ALLOWED_SKIPS = ("slow:", "packaging:")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    # In CI a skipped test is a test that did not run: a missing optional library, browser or
    # system package fails the run instead of hiding behind a skip.
    outcome = yield
    report = outcome.get_result()
    if os.environ.get("SNAKEIK_REQUIRE_ALL") != "1" or not report.skipped:
        return
    reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
    reason = reason.removeprefix("Skipped: ")
    if not reason.startswith(_ALLOWED_SKIPS):
        report.outcome = "failed"
        report.longrepr = f"skipped in CI (SNAKEIK_REQUIRE_ALL=1): {reason}"
