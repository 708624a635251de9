"""The reliability suite's verdicts: each test is marked `verdict(...)` (clear error, nothing
lost, resumed exactly), and the terminal summary counts the passed tests by verdict."""

import collections

import pytest

VERDICTS = ("clear error", "nothing lost", "resumed exactly")


def pytest_configure(config):
    config.addinivalue_line("markers", "verdict(name): what a reliability test shows")


def pytest_collection_modifyitems(items):
    for item in items:
        marker = item.get_closest_marker("verdict")
        if marker is not None and marker.args[0] not in VERDICTS:
            raise pytest.UsageError(f"{item.nodeid}: unknown verdict {marker.args[0]!r}")


def pytest_terminal_summary(terminalreporter):
    counts, failed = collections.Counter(), collections.Counter()
    for outcome, bucket in (("passed", counts), ("failed", failed)):
        for report in terminalreporter.stats.get(outcome, []):
            if report.when == "call" and "verdict" in report.keywords:
                bucket[report.user_properties_verdict] += 1
    if counts or failed:
        terminalreporter.write_sep("-", "reliability verdicts (passed / failed)")
        for verdict in VERDICTS:
            terminalreporter.write_line(f"{verdict}: {counts[verdict]} / {failed[verdict]}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    marker = item.get_closest_marker("verdict")
    report.user_properties_verdict = marker.args[0] if marker else None
