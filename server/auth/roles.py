"""Roles, in order: each one may do everything the ones before it may."""

from __future__ import annotations

from enum import StrEnum


class Role(StrEnum):
    """``viewer`` reads; ``operator`` runs tests and records specimens; ``engineer`` edits
    profiles, limits and API keys; ``admin`` manages users."""

    viewer = "viewer"
    operator = "operator"
    engineer = "engineer"
    admin = "admin"

    @property
    def rank(self) -> int:
        return ORDER.index(self)

    def allows(self, needed: Role) -> bool:
        """True if this role may do what ``needed`` may."""
        return self.rank >= needed.rank


ORDER = (Role.viewer, Role.operator, Role.engineer, Role.admin)
