"""The host's pace: a fixed mix of the kind of work a control tick does, timed alone.

This VM's whole-tick figure moves ~15 % between hours with no change to the code (the host is
shared; its steal time reads 0). The probe lets a reader tell the code's cost from the host's
pace: it does, a round, what a tick does in kind — Python method calls and attribute reads,
small NumPy operations on 6-vectors and a 6×6 matrix, compiled-kernel dispatches with array
arguments — and is timed as the tick is (the quickest of several batches, pinned). The engine
benchmark prints the tick in probe rounds beside its µs: that ratio follows the code, the µs
follow the code and the host.

Usage::

    .venv/bin/python benchmarks/host_probe.py [--batches 7]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import TypeVar

import numpy as np
from numba import njit

ROUNDS = 20_000  # a batch: ~40 ms on this VM
T = TypeVar("T")


@njit(cache=True, nogil=True)
def _kernel(a: np.ndarray, x: np.ndarray, out: np.ndarray) -> float:  # pragma: no cover (numba)
    s = 0.0
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += a[i, j] * x[j]
        out[i] = acc
        s += acc * acc
    return s


class _Part:
    """A small object read and updated as the tick's components are."""

    def __init__(self) -> None:
        self.gain, self.limit, self.state = 0.5, 10.0, 0.0

    def step(self, u: float) -> float:
        v = self.state + self.gain * (u - self.state)
        self.state = v if abs(v) < self.limit else self.limit
        return self.state


def _batch(rounds: int) -> float:
    """Seconds for ``rounds`` rounds."""
    rng = np.random.default_rng(0)
    a, x = rng.standard_normal((6, 6)), rng.standard_normal(6)
    out, y = np.empty(6), np.empty(6)
    parts = [_Part() for _ in range(6)]
    t0 = time.perf_counter()
    for k in range(rounds):
        u = float(k & 7)
        for p in parts:  # Python calls and attributes
            u = p.step(u)
        np.add(x, x, out=y)  # small NumPy operations, one new array (nothing fed back:
        z = a @ y  # the values stay the same, no overflow or subnormal numbers)
        _kernel(a, z, out)  # compiled dispatches
        _kernel(a, x, y)
    return time.perf_counter() - t0


def probe_us(batches: int = 7, rounds: int = ROUNDS) -> float:
    """µs per probe round: the quickest of ``batches`` batches (noise only ever adds time)."""
    _batch(10)  # compile (or load the cache) and warm up
    return 1e6 * min(_batch(rounds) for _ in range(batches)) / rounds


def probed(run: Callable[[], T], batches: int = 3) -> tuple[T, tuple[float, float]]:
    """``run()``'s result and the probe just before and just after it (µs a round)."""
    before = probe_us(batches)
    result = run()
    return result, (before, probe_us(batches))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=7)
    args = parser.parse_args(argv)
    print(f"host probe {probe_us(max(1, args.batches)):.3f} µs a round")
    return 0


if __name__ == "__main__":
    sys.exit(main())
