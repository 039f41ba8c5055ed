"""The live hub: a slow subscriber loses its own oldest messages; nobody else waits for it."""

from __future__ import annotations

import asyncio
import json
import time

import numpy as np

from engine import channels as ch
from server.live import LIVE_CHANNELS, FrameBuilder, Hub


def test_slow_subscriber_drops_oldest_and_publisher_never_blocks() -> None:
    async def scenario() -> tuple[list[int], int, list[int], float]:
        hub = Hub(max_queue=4)
        slow = hub.subscribe()
        fast = hub.subscribe()
        got_fast: list[int] = []

        async def read_fast() -> None:
            while len(got_fast) < 20:
                got_fast.append((await fast.queue.get()).data["i"])

        reader = asyncio.create_task(read_fast())

        def publisher() -> float:  # another thread, as the host's reader thread is
            worst = 0.0
            for i in range(20):
                t = time.perf_counter()
                hub.publish(1, {"i": i})
                worst = max(worst, time.perf_counter() - t)
                time.sleep(0.005)
            return worst

        publish_s = await asyncio.to_thread(publisher)
        await asyncio.wait_for(reader, 5)
        slow_got = [slow.queue.get_nowait().data["i"] for _ in range(slow.queue.qsize())]
        return slow_got, slow.dropped, got_fast, publish_s

    slow_got, dropped, fast_got, publish_s = asyncio.run(scenario())
    assert fast_got == list(range(20))  # the reading client gets everything, in order
    assert slow_got == [16, 17, 18, 19]  # the slow one keeps the newest four
    assert dropped == 16
    assert publish_s < 0.05  # one publish never waits for a subscriber


def test_subscriber_of_another_run_gets_nothing() -> None:
    async def scenario() -> int:
        hub = Hub()
        sub = hub.subscribe(run_id=2)
        hub.publish(1, {"type": "frame"})
        await asyncio.sleep(0.01)
        return sub.queue.qsize()

    assert asyncio.run(scenario()) == 0


def test_frames_batch_decimated_samples_with_every_live_channel() -> None:
    frames: list[dict] = []
    clock = iter(np.arange(0.0, 10.0, 0.01))
    fb = FrameBuilder(
        frames.append,
        rate_hz=1000.0,
        frame_hz=30.0,
        sample_hz=200.0,
        clock=lambda: float(next(clock)),
    )
    block = np.zeros((10, ch.N_CHANNELS))
    for k in range(30):  # 300 ms of 10-row blocks, one block per 10 ms of wall time
        block[:, 0] = (np.arange(10) + 10 * k) / 1000.0
        fb.add(block.copy())
    assert 9 <= len(frames) <= 12  # ~30 Hz
    assert set(frames[-1]["samples"]) == set(LIVE_CHANNELS)
    assert {"leg_force_1", "meas_Fz", "kp_6"} <= set(LIVE_CHANNELS)
    t = [v for f in frames for v in f["samples"]["t"]]
    assert np.allclose(np.diff(t), 0.005)  # every 5th tick: 200 samples/s, none lost between frames
    json.dumps(frames[-1], allow_nan=False)


def test_a_full_queue_drops_frames_and_keeps_events_and_done() -> None:
    async def scenario() -> tuple[list[str], int]:
        hub = Hub(max_queue=3)
        slow = hub.subscribe()
        for kind in ("frame", "event", "frame", "frame", "event", "frame", "done"):
            hub.publish(1, {"type": kind})
        await asyncio.sleep(0.01)
        got = [slow.queue.get_nowait().data["type"] for _ in range(slow.queue.qsize())]
        return got, slow.dropped

    got, dropped = asyncio.run(scenario())
    assert got == ["event", "event", "done"]  # the news, in order; every frame made way for it
    assert dropped == 4
