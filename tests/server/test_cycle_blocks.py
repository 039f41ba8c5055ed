"""Cycle summaries packed in blocks (server/store/cycles.py): what the writer stored is what the
readers return (float32 values, float64 times), whatever the filter, across block boundaries and
the open block; a resumed run's writer continues the open block; readers decode only the blocks
they need.

On the real database (SQLite file and PostgreSQL), written by the gated SampleWriter as a fatigue
run's writer does (cycles commit with their checkpoint), read through GET /api/runs/{id}/cycles.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from server.db.models import CycleBlock
from server.runs.writer import SampleWriter, ShippedCycles
from server.store import cycle_read
from server.store import cycles as cycle_store
from server.store import runs as run_store

BLOCK = cycle_store.BLOCK
FIRST_WRITER = 1_500  # cycles the first writer stores; a resumed one stores the rest
TOTAL = 2 * BLOCK + 552  # three blocks, the last one open


def _run(client: TestClient) -> int:
    r = client.post("/api/runs", json={"profile": "lcf", "pacing": "fast", "start": False})
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _cycles(channel: str, numbers: range, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Summaries like an HCF run's (20 Hz, 62.6 / 6.3 kN), chained in time; some without a
    stiffness; cycle 1000 and the last flagged as stored with their waveform."""
    out = []
    for n in numbers:
        out.append({
            "channel": channel, "cycle": n, "t_start": 1.0 + 0.05 * (n - 1),
            "t_end": 1.0 + 0.05 * n, "peak": 62_555.6 + rng.normal(0, 5),
            "valley": 6_255.6 + rng.normal(0, 5), "cmd_peak": 62_555.6, "cmd_valley": 6_255.6,
            "disp_peak": 3.1e-4 + rng.normal(0, 1e-8), "disp_valley": 3.1e-5 + rng.normal(0, 1e-8),
            "stiffness": None if n % 500 == 0 else 2.02e8 + rng.normal(0, 1e5),
            "energy": rng.normal(0.4, 0.1), "waveform": n in (1000, TOTAL),
        })  # fmt: skip
    return out


def _checkpoint(cycles: int) -> dict[str, Any]:
    return {"program_time_s": float(cycles), "state": "running", "cycles_done": cycles,
            "loop": b"loop", "log": b"log"}  # fmt: skip


def _write(
    client: TestClient,
    rid: int,
    rows: list[dict[str, Any]],
    *,
    done: int,
    waveforms: Sequence[int] = (),
) -> None:
    """Rows through a gated writer, 40 cycles to a checkpoint; ``done``: the cycles of the
    checkpoint a recovered run starts from."""
    finished = threading.Event()
    sessions = client.app.state.console.sessions  # type: ignore[attr-defined]
    w = SampleWriter(rid, sessions, ShippedCycles("Fz", TOTAL, done), commit_interval_s=0.002,
                     on_finished=lambda _: finished.set(), gated=True)  # fmt: skip
    w.start()
    for k in range(0, len(rows), 40):
        chunk = rows[k : k + 40]
        w.put("cycles", chunk)
        w.put("checkpoint", _checkpoint(max(c["cycle"] for c in chunk)))
    if waveforms:
        w.put("waveforms", list(waveforms))
        w.put("checkpoint", _checkpoint(TOTAL))
    w.put("done", {"end_state": "finished", "end_reason": "test"})
    assert finished.wait(30)


def _same(got: dict[str, Any], want: dict[str, Any]) -> None:
    assert (got["cycle"], got["channel"]) == (want["cycle"], want["channel"])
    assert (got["t_start"], got["t_end"]) == (want["t_start"], want["t_end"])  # float64
    for name in ("peak", "valley", "cmd_peak", "cmd_valley", "disp_peak", "disp_valley",
                 "energy"):  # fmt: skip
        assert got[name] == float(np.float32(want[name])), name  # float32: 7 digits
    if want["stiffness"] is None:
        assert got["stiffness"] is None
    else:
        assert got["stiffness"] == float(np.float32(want["stiffness"]))
    assert got["mean"] == 0.5 * (got["peak"] + got["valley"])
    assert got["range"] == got["peak"] - got["valley"]


@pytest.fixture
def written(client: TestClient) -> tuple[int, dict[tuple[int, str], dict[str, Any]]]:
    """A run whose cycles two writers stored: the first up to FIRST_WRITER, then a resumed one
    (as RunManager.recover starts it) the rest, with the final cycles flagged afterwards."""
    rng = np.random.default_rng(3)
    rid = _run(client)
    fz = _cycles("Fz", range(1, TOTAL + 1), rng)
    mx = _cycles("Mx", range(1, 31), rng)
    first = sorted(fz[:FIRST_WRITER] + mx, key=lambda c: c["cycle"])
    _write(client, rid, first, done=0)
    _write(client, rid, fz[FIRST_WRITER:], done=FIRST_WRITER, waveforms=[3, 2100, TOTAL + 5])
    for c in fz:
        c["waveform"] = c["waveform"] or c["cycle"] in (3, 2100)
    return rid, {(c["cycle"], c["channel"]): c for c in fz + mx}


def test_a_resumed_writer_continues_the_open_block(client: TestClient, written) -> None:
    rid, _ = written
    with client.app.state.console.sessions() as s:  # type: ignore[attr-defined]
        blocks = s.execute(
            select(CycleBlock.channel, CycleBlock.first_cycle, CycleBlock.n)
            .where(CycleBlock.run_id == rid)
            .order_by(CycleBlock.channel, CycleBlock.first_cycle)
        ).all()
        assert run_store.last_cycle(s, rid) == TOTAL and run_store.last_cycle(s, rid, "Mx") == 30
    # the first writer left 1025…1500 open; the second filled it and went on
    assert [tuple(b) for b in blocks] == [
        ("Fz", 1, BLOCK), ("Fz", BLOCK + 1, BLOCK), ("Fz", 2 * BLOCK + 1, 552), ("Mx", 1, 30)
    ]  # fmt: skip


def test_the_cycles_api_returns_what_was_written(client: TestClient, written) -> None:
    rid, want = written
    url = f"/api/runs/{rid}/cycles"

    def get(**params: Any) -> list[dict[str, Any]]:
        r = client.get(url, params={"limit": 10_000, **params})
        assert r.status_code == 200, r.text
        for c in (rows := r.json()):
            _same(c, want[c["cycle"], c["channel"]])
        return rows

    def keys(rows: list[dict[str, Any]]) -> list[tuple[int, str]]:
        return [(c["cycle"], c["channel"]) for c in rows]

    everything = sorted(want)
    assert keys(get()) == everything  # by cycle, then channel
    assert keys(get(channel="Fz")) == [(n, "Fz") for n in range(1, TOTAL + 1)]
    # bounds across block boundaries and into the open block
    assert keys(get(channel="Fz", first=1020, last=1030)) == [(n, "Fz") for n in range(1020, 1031)]
    assert keys(get(first=2040, last=2060, channel="Fz"))[-1] == (2060, "Fz")
    assert keys(get(first=25, last=32)) == [k for k in everything if 25 <= k[0] <= 32]
    # pages: offsets counted across channels and blocks
    assert keys(get(offset=40, limit=5)) == everything[40:45]
    assert keys(get(offset=2000, limit=100)) == everything[2000:2100]
    assert (
        keys(get(first=1000, offset=1500, limit=20))
        == [k for k in everything if k[0] >= 1000][1500:1520]
    )
    assert get(offset=len(everything)) == []
    # thinning and the log-spaced pick
    assert keys(get(every=250)) == [k for k in everything if k[0] % 250 == 0]
    assert keys(get(every=7, offset=3, limit=50)) == [k for k in everything if k[0] % 7 == 0][3:53]
    picked = get(channel="Fz", spacing="log", points=40)
    numbers = [c["cycle"] for c in picked]
    assert numbers == run_store.log_spaced(1, TOTAL, 40)
    # the stored waveforms: flagged with their cycle (1000, the last) or later (3 in a closed
    # block, 2100 in the open one)
    logged = [(n, "Fz") for n in (3, 1000, 2100, TOTAL)]
    assert keys(get(waveform=True)) == logged
    assert [c["waveform"] for c in get(first=999, last=1001, channel="Fz")] == [False, True, False]
    assert keys(get(waveform=False, channel="Fz")) == [
        (n, "Fz") for n in range(1, TOTAL + 1) if (n, "Fz") not in logged
    ]
    assert keys(get(waveform=False, every=1000)) == [(2000, "Fz")]
    assert keys(get(waveform=True, first=2000)) == logged[2:]
    pick = run_store.log_spaced(1, TOTAL, 10)
    r = client.get(url, params={"waveform": True, "spacing": "log", "points": 10})
    assert [c["cycle"] for c in r.json()] == [n for n, _ in logged if n in pick]


def test_readers_decode_only_the_blocks_they_need(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    rid = _run(client)
    n = 40 * BLOCK
    rows = _cycles("Fz", range(1, n + 1), np.random.default_rng(4))
    sessions = client.app.state.console.sessions  # type: ignore[attr-defined]
    appender = cycle_store.Appender(rid)
    for k in range(0, n, 4 * BLOCK):
        with sessions() as s:
            appender.add(s, rows[k : k + 4 * BLOCK])
            s.commit()
        appender.committed()
    decoded: list[int] = []
    real = cycle_store.decode

    def counting(codec: str, data: bytes, size: int) -> Any:
        decoded.append(size)
        return real(codec, data, size)

    monkeypatch.setattr(cycle_read, "decode", counting)  # the readers' decode
    with sessions() as s:
        numbers = run_store.log_spaced(1, n, 200)
        got = run_store.cycles(s, rid, numbers=numbers)
        assert [c.cycle for c in got] == numbers
        holding = {(k - 1) // BLOCK for k in numbers}
        assert len(decoded) == len(holding) < 40  # the blocks holding the pick, once each
        decoded.clear()
        tail = run_store.cycles(s, rid, limit=10, offset=n - 10)  # a report's last rows
        assert [c.cycle for c in tail] == list(range(n - 9, n + 1)) and len(decoded) == 1
        decoded.clear()
        assert [c.cycle for c in run_store.cycles(s, rid, every=10 * BLOCK)] == [
            10 * BLOCK * k for k in range(1, 5)
        ]
        assert len(decoded) == 4
        decoded.clear()
        logged = run_store.cycles(s, rid, waveform=True)  # 1000 and TOTAL: blocks 0 and 2
        assert [c.cycle for c in logged] == [1000, TOTAL] and len(decoded) == 2
        decoded.clear()
        assert cycle_store.count(s, rid) == n and run_store.last_cycle(s, rid) == n
        assert decoded == []  # from the block index alone


def test_a_cycle_stored_twice_is_refused(client: TestClient) -> None:
    rid = _run(client)
    rows = _cycles("Fz", range(1, 11), np.random.default_rng(5))
    sessions = client.app.state.console.sessions  # type: ignore[attr-defined]
    appender = cycle_store.Appender(rid)
    with sessions() as s:
        appender.add(s, rows)
        s.commit()
    appender.committed()
    with sessions() as s, pytest.raises(ValueError, match="cycle 10 is already stored"):
        cycle_store.Appender(rid).add(s, rows[-1:])  # a new writer loads the open block


@pytest.mark.parametrize("chained", [True, False])
def test_the_codec_round_trips(chained: bool) -> None:
    rng = np.random.default_rng(6)
    n = 300
    t_end = 5e5 + np.cumsum(rng.uniform(0.04, 0.06, n))
    t_start = np.concatenate([[5e5], t_end[:-1]]) if chained else t_end - 0.01
    values = rng.normal(1e4, 1e3, (len(cycle_store.VALUES), n))
    values[6, ::7] = np.nan
    codec, data = cycle_store.encode(t_start, t_end, values)
    assert codec == (cycle_store.CHAINED if chained else cycle_store.PAIRED)
    ts, te, vs = cycle_store.decode(codec, data, n)
    assert np.array_equal(ts, t_start) and np.array_equal(te, t_end)
    assert np.array_equal(vs, values.astype(np.float32), equal_nan=True)
    raw = ((n + 1) if chained else 2 * n) * 8 + len(cycle_store.VALUES) * n * 4
    assert len(data) < raw
