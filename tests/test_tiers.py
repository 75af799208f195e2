"""The test tiers: the per-edit tier runs a share of each Hypothesis budget (conftest.py)."""

from __future__ import annotations

import pytest
from conftest import quick_examples
from hypothesis import given, settings
from hypothesis import strategies as st

WRITTEN = 40
RUNS: list[int] = []


@settings(max_examples=WRITTEN, deadline=None, database=None)
@given(st.integers())
def test_a_budget_written_in_a_test(n: int) -> None:
    RUNS.append(n)


def test_the_tier_runs_its_share_of_the_written_budget(request: pytest.FixtureRequest) -> None:
    if "test_a_budget_written_in_a_test" not in {i.name for i in request.session.items}:
        pytest.skip("runs after test_a_budget_written_in_a_test only")
    quick = settings.get_current_profile_name() == "quick"
    assert len(RUNS) == (quick_examples(WRITTEN) if quick else WRITTEN)
    assert quick_examples(WRITTEN) == 10 and quick_examples(7) == 7 and quick_examples(300) == 75
