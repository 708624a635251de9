"""The study reports' bootstrap at 200 resamples in these tests, not the 5000 a kept page uses:
rliable's probability of improvement runs one Mann-Whitney test per resample and stratum, which
made the report tests the slowest of the suite without changing what they assert."""

import pytest


@pytest.fixture(autouse=True)
def _fewer_resamples(monkeypatch):
    from experiments import study_report

    monkeypatch.setattr(study_report, "REPS", 200)
