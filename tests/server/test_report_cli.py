"""``hexatest report RUN_ID`` writes the report of a stored run from the database alone."""

from __future__ import annotations

import io
from pathlib import Path

import pypdf
import pytest

from server.cli import main
from server.settings import Settings

from .conftest import admin_client, wait_for_end


def test_report_command_writes_pdf_and_html(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = Settings(data_dir=tmp_path / "data", default_pacing="fast", viser_enabled=False)
    with admin_client(settings) as c:
        r = c.post("/api/runs", json={"profile": "tension-bending-torsion", "start": True})
        rid = wait_for_end(c, r.json()["id"])["id"]
    monkeypatch.chdir(tmp_path)
    assert main(["report", str(rid), "--data-dir", str(tmp_path / "data")]) == 0
    pdf = (tmp_path / f"run-{rid}-report.pdf").read_bytes()
    text = "".join(p.extract_text() for p in pypdf.PdfReader(io.BytesIO(pdf)).pages)
    assert "program completed" in text
    out = tmp_path / "r.html"
    assert (
        main(
            [
                "report",
                str(rid),
                "--format",
                "html",
                "--out",
                str(out),
                "--data-dir",
                str(tmp_path / "data"),
            ]
        )
        == 0
    )
    assert "tension-bending-torsion" in out.read_text()
    assert main(["report", "999", "--data-dir", str(tmp_path / "data")]) == 2  # not found
