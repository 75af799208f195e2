"""Shared test fixtures: where the example inputs live; the Hypothesis budgets of the tiers.

- ``examples_dir``: the project's own ``examples/`` (always present).
- ``shared_examples``: ``<repo>/../shared/examples``; tests that use it are skipped
  when that folder is absent (a fresh clone has no ``../shared``).
- Hypothesis: the ``max_examples`` written in a test is the full suite's (CI). The
  per-edit tier (``-m "not slow"``) runs the profile ``quick``: a quarter of each test's
  number, at least 10; every run draws new examples and replays the saved failures
  first. ``--hypothesis-profile=full`` (or ``quick``) chooses either explicitly.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import is_hypothesis_test, settings

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"
SHARED_EXAMPLES = REPO.parent / "shared" / "examples"

QUICK_SHARE, QUICK_MIN = 4, 10  # the per-edit tier's share of each test's max_examples
settings.register_profile("full")
settings.register_profile("quick")  # the share is taken below, test by test


def quick_tier(config: pytest.Config) -> bool:
    """The per-edit tier: this run leaves the slow tests out (``-m "not slow"``)."""
    return "not slow" in (config.option.markexpr or "")


def pytest_configure(config: pytest.Config) -> None:
    chosen = config.getoption("hypothesis_profile", None)
    settings.load_profile(chosen or ("quick" if quick_tier(config) else "full"))


def pytest_report_header(config: pytest.Config) -> str:
    name = settings.get_current_profile_name()
    how = f"1/{QUICK_SHARE} of each max_examples" if name == "quick" else "max_examples as written"
    return f"hypothesis budget: profile {name!r}, {how}"


def quick_examples(n: int) -> int:
    """What the profile ``quick`` runs of a test written with ``max_examples=n``."""
    return min(n, max(QUICK_MIN, n // QUICK_SHARE))


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    if settings.get_current_profile_name() != "quick":
        return
    done: set[int] = set()
    for item in items:
        fn = getattr(item, "obj", None)
        if fn is None or not is_hypothesis_test(fn) or id(fn) in done:
            continue
        done.add(id(fn))
        # @settings(...) keeps its object here, and @given reads it when the test runs
        # (Hypothesis 6); a rename would fail here loudly rather than run the full count.
        written = fn._hypothesis_internal_use_settings
        fn._hypothesis_internal_use_settings = settings(
            written, max_examples=quick_examples(written.max_examples)
        )


@pytest.fixture(scope="session")
def examples_dir() -> Path:
    """The project's ``examples/`` folder (parts/ and kits/)."""
    return EXAMPLES


@pytest.fixture(scope="session")
def shared_examples() -> Path:
    """``<repo>/../shared/examples``; skips the test when it does not exist."""
    if not SHARED_EXAMPLES.is_dir():
        pytest.skip(f"{SHARED_EXAMPLES} does not exist")
    return SHARED_EXAMPLES
