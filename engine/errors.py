"""The engine's exception hierarchy. Callers at the edge map these to exit codes or HTTP."""

from __future__ import annotations


class EngineError(Exception):
    """Base of every error the engine raises on purpose."""


class ConfigError(EngineError):
    """A machine, specimen or profile file is invalid (the message names the field)."""


class KinematicsError(EngineError):
    """Forward kinematics did not converge or a pose is outside the workspace."""


class WorkspaceViolation(KinematicsError):
    """A pose violates the stroke or a joint cone angle."""


class IllegalTransition(EngineError):
    """A run-state transition that the transition table does not allow."""


class MachineFault(EngineError):
    """The machine reported a fault or a sensor gave a non-finite value."""


class LimitViolation(EngineError):
    """A software limit tripped."""
