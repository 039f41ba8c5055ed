"""Specimen records: the lab's ID, material, geometry and notes (plus a simulator model)."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from ..db.models import Specimen


def get(session: Session, specimen_id: int) -> Specimen | None:
    return session.get(Specimen, specimen_id)


def by_code(session: Session, code: str) -> Specimen | None:
    return session.scalar(select(Specimen).where(Specimen.code == code))


def listing(session: Session, *, search: str | None, limit: int, offset: int) -> list[Specimen]:
    q = select(Specimen)
    if search:
        like = f"%{search}%"
        q = q.where(Specimen.code.ilike(like) | Specimen.material.ilike(like))
    return list(session.scalars(q.order_by(Specimen.id.desc()).limit(limit).offset(offset)))
