"""Storage: SQLAlchemy models, the engine factory and Alembic migrations."""

from .engine import make_engine, make_sessionmaker
from .migrate import upgrade_to_head
from .models import Base

__all__ = ["Base", "make_engine", "make_sessionmaker", "upgrade_to_head"]
