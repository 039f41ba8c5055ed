"""Specimen records, and the simulator's built-in specimen models."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path, Query, status
from pydantic import ValidationError

from engine.specimens import SpecimenConfig, available_specimens

from ...db.models import Specimen
from ...errors import Conflict, Invalid, NotFound
from ...services.profiles import specimen_model
from ...store import audit
from ...store import specimens as store
from ..deps import READ, ConsoleDep, OperatorDep, SessionDep
from ..schemas import SpecimenCreate, SpecimenPublic

router = APIRouter(prefix="/api/specimens", tags=["specimens"], dependencies=READ)
Id = Annotated[int, Path(ge=1, le=2**31 - 1)]  # an INTEGER key


@router.get("/models")
def list_models(console: ConsoleDep) -> list[dict[str, Any]]:
    """The simulator's built-in specimen models (profiles/specimens/*.yaml)."""
    out = []
    for name in available_specimens(console.specimen_dirs()):
        m = specimen_model(name, console.specimen_dirs())
        out.append({"name": name, "model": m.model_dump(mode="json")})
    return out


def _model(value: str | dict[str, Any] | None, console: ConsoleDep) -> dict[str, Any] | None:
    if value is None:
        return None
    if isinstance(value, str):
        return specimen_model(value, console.specimen_dirs()).model_dump(mode="json")
    try:
        return SpecimenConfig.model_validate(value).model_dump(mode="json")
    except ValidationError as err:
        e = err.errors(include_url=False)[0]
        loc = ".".join(str(p) for p in e["loc"])
        raise Invalid(f"model.{loc}: {e['msg']}", field=f"model.{loc}") from None


@router.get("", response_model=list[SpecimenPublic])
def list_specimens(
    s: SessionDep,
    search: Annotated[str | None, Query(max_length=80)] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
) -> list[Specimen]:
    return store.listing(s, search=search, limit=limit, offset=offset)


@router.post("", response_model=SpecimenPublic, status_code=status.HTTP_201_CREATED)
def create_specimen(
    body: SpecimenCreate, s: SessionDep, console: ConsoleDep, who: OperatorDep
) -> Specimen:
    if store.by_code(s, body.code) is not None:
        raise Conflict(f"specimen {body.code!r} exists", field="code")
    row = Specimen(
        code=body.code,
        material=body.material,
        geometry=body.geometry,
        notes=body.notes,
        model=_model(body.model, console),
    )
    s.add(row)
    s.flush()
    audit.record(s, who.actor, "specimen.create", f"specimen:{row.id}", detail={"code": body.code})
    s.commit()
    return row


@router.get("/{specimen_id}", response_model=SpecimenPublic)
def get_specimen(specimen_id: Id, s: SessionDep) -> Specimen:
    row = store.get(s, specimen_id)
    if row is None:
        raise NotFound(f"specimen {specimen_id} not found")
    return row
