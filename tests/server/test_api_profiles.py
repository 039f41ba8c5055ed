"""Profiles through the API: built-ins, create, versioned edits, machine limits as 422."""

from __future__ import annotations

import copy

from fastapi.testclient import TestClient


def _doc(client: TestClient, name: str = "tension-bending-torsion") -> dict:
    return copy.deepcopy(client.get(f"/api/profiles/{name}").json()["document"])


def test_builtins_are_loaded_as_version_1(client: TestClient) -> None:
    names = {p["name"]: p for p in client.get("/api/profiles").json()}
    assert {"tension-bending-torsion", "six-component"} <= set(names)
    assert names["six-component"]["builtin"] is True
    assert names["six-component"]["version"] == 1
    assert set(names["six-component"]["variants"]) == {"sine", "triangle", "rectangular"}


def test_schema_is_served(client: TestClient) -> None:
    schema = client.get("/api/profiles/schema").json()
    assert "variants" in schema["properties"]
    assert "VariantSpec" in schema["$defs"]


def test_create_then_edit_makes_versions(client: TestClient) -> None:
    doc = _doc(client)
    doc["name"] = "my-tbt"
    r = client.post(
        "/api/profiles",
        json={"document": doc, "reason": "new method"},
    )
    assert r.status_code == 201, r.text
    assert r.json()["version"] == 1
    assert client.post("/api/profiles", json={"document": doc}).status_code == 409

    doc["duration_s"] = 1.5
    r = client.put("/api/profiles/my-tbt", json={"document": doc, "reason": "shorter"})
    assert r.status_code == 200, r.text
    assert r.json()["version"] == 2
    # unchanged document: no new version
    assert client.put("/api/profiles/my-tbt", json={"document": doc}).json()["version"] == 2
    versions = client.get("/api/profiles/my-tbt/versions").json()
    assert [v["version"] for v in versions] == [1, 2]
    assert versions[1]["reason"] == "shorter"
    old = client.get("/api/profiles/my-tbt/versions/1").json()
    assert old["document"]["duration_s"] == 2.0


def test_invalid_document_names_the_field(client: TestClient) -> None:
    doc = _doc(client)
    doc["name"] = "bad-one"
    doc["variants"]["triangle"]["channels"]["Fz"][0]["frequency_hz"] = -3
    r = client.post("/api/profiles", json={"document": doc})
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert detail["field"] == "variants.triangle.channels.Fz.0.triangle.frequency_hz"
    assert "greater than 0" in detail["message"]


def test_load_beyond_the_machine_is_refused_naming_field_and_limit(client: TestClient) -> None:
    doc = _doc(client)
    doc["name"] = "too-strong"
    doc["variants"]["triangle"]["channels"]["Fz"][0]["amplitude"] = 2.0e5
    r = client.post("/api/profiles", json={"document": doc})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail["field"] == "variants.triangle.channels.Fz"
    assert detail["limit"] == 30000.0
    assert "actuator force limit is 30.0 kN" in detail["message"]


def test_stroke_beyond_the_machine_is_refused(client: TestClient) -> None:
    doc = _doc(client, "six-component")
    doc["name"] = "too-far"
    # the softened specimen of case 5.2 at 10 %: a 30 N·m torque turns it ~15 mrad ... make it far
    for v in doc["variants"].values():
        v["channels"]["Mz"][0]["amplitude"] = 1500.0
    r = client.post("/api/profiles", json={"document": doc})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail["field"].endswith("channels.Mz")
    assert "stroke" in detail["message"] or "cone" in detail["message"]


def test_unknown_profile_is_404_and_bad_name_422(client: TestClient) -> None:
    assert client.get("/api/profiles/nope").status_code == 404
    assert client.get("/api/profiles/Bad Name!").status_code == 422
    assert client.get("/api/profiles/nope/versions/0").status_code == 422


def test_rename_through_put_is_refused(client: TestClient) -> None:
    doc = _doc(client)
    r = client.put("/api/profiles/six-component", json={"document": doc})
    assert r.status_code == 422
    assert r.json()["detail"]["field"] == "name"
