"""Latency of ``maggibot simulate --live``: from the moment a sample is due to its arrival at a client.

    python benchmarks/bench_live.py [--scenario examples/paper.toml] [--fmu FILE]

Runs ``maggibot simulate SCENARIO --live --port 0 --realtime 1 --time-origin wall`` and
subscribes to ``/robot/pose`` with a WebSocket client (``websockets``, subprotocol
``foxglove.sdk.v1``) on 127.0.0.1.  With ``--time-origin wall`` at real time, a message's log
time is the wall-clock instant its sample is due (the run is paced from the same instant), so
``arrival - log time`` is the end-to-end latency: the simulating process, the batching towards
the writer process (at most 20 ms with --live), message packing, the SDK server and the socket.
Prints the median, 95th percentile and maximum over the run, and how many poses arrived.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import websockets

from maggibot.fmus import build_fmu

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


async def _collect(port: int) -> list[int]:
    """Latencies [ns] of every /robot/pose message until the server closes."""
    lat: list[int] = []
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
        channel = None
        while channel is None:
            msg = json.loads(await ws.recv())
            if msg["op"] == "advertise":
                channel = next((c["id"] for c in msg["channels"] if c["topic"] == "/robot/pose"), None)
        sub = {"op": "subscribe", "subscriptions": [{"id": 1, "channelId": channel}]}
        await ws.send(json.dumps(sub))
        try:
            while True:
                data = await ws.recv()
                now = time.time_ns()
                if isinstance(data, bytes) and data[0] == 0x01:
                    lat.append(now - struct.unpack_from("<Q", data, 5)[0])
        except websockets.ConnectionClosed:
            pass
    return lat


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=EXAMPLES / "paper.toml")
    ap.add_argument("--fmu", type=Path, default=None, help="FMU to use (default: build one)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_live_") as tmp:
        fmu = args.fmu or build_fmu(Path(tmp))
        cmd = [sys.executable, "-m", "maggibot", "simulate", str(args.scenario), "--out", f"{tmp}/live.mcap"]
        cmd += ["--fmu", str(fmu), "--live", "--port", "0", "--realtime", "1", "--time-origin", "wall"]
        proc = subprocess.Popen([*cmd, "--quiet"], stderr=subprocess.PIPE, text=True)
        assert proc.stderr is not None
        m = re.match(r"live: ws://127\.0\.0\.1:(\d+) ", proc.stderr.readline())
        if not m:
            proc.kill()
            raise SystemExit("no live line from maggibot simulate")
        lat = sorted(asyncio.run(_collect(int(m.group(1)))))
        proc.wait(60)
    if not lat:
        raise SystemExit("no poses arrived")
    ms = [x * 1e-6 for x in lat]
    p95 = ms[min(len(ms) - 1, int(0.95 * len(ms)))]
    print(f"{args.scenario.name} at 1 x real time, load average {os.getloadavg()[0]:.2f}: {len(ms)} poses")
    print(
        f"latency [ms]: median {statistics.median(ms):.1f}, 95 % {p95:.1f}, max {ms[-1]:.1f}, min {ms[0]:.1f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
