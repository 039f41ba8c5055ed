"""Hosting the engine in its own process, so API and streaming load cannot stall the control loop.

The narrow channel: a :class:`RunSpec` goes in at spawn, operator commands go in through one
queue, and messages (sample blocks, events, status, the final summary) come out through another.
"""

from .host import EngineHost, HostCallbacks
from .protocol import RunSpec

__all__ = ["EngineHost", "HostCallbacks", "RunSpec"]
