"""Fixtures for every suite."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from argon2 import PasswordHasher

from server.auth import passwords


@pytest.fixture(autouse=True, scope="session")
def cheap_password_hashes() -> Iterator[None]:
    """argon2id at its production cost takes ~0.5 s a hash on the 2-core machine; the tests log
    in hundreds of times, so they use the cheapest parameters (same code path, same format)."""
    production = passwords._HASHER
    passwords._HASHER = PasswordHasher(time_cost=1, memory_cost=64, parallelism=1)
    passwords._dummy.cache_clear()
    try:
        yield
    finally:
        passwords._HASHER = production
        passwords._dummy.cache_clear()
