"""The live 3-D view of the machine (viser), fed from the run manager without blocking it."""

from .feed import Batch, SceneFeed
from .live import LiveScene
from .traces import Traces

__all__ = ["Batch", "LiveScene", "SceneFeed", "Traces"]
