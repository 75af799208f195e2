"""Shared test fixtures: where the example inputs live.

- ``examples_dir``: the project's own ``examples/`` (always present).
- ``shared_examples``: ``<repo>/../shared/examples``; tests that use it are skipped
  when that folder is absent (a fresh clone has no ``../shared``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"
SHARED_EXAMPLES = REPO.parent / "shared" / "examples"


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
