"""The explorer as a server: N concurrent sessions, each a websocket client that opens a
session and pulls its document (what a browser tab does first);
the time from the request to a document holding the predicted numbers, at the median and the
95th percentile; then many sessions one after another and the server's resident memory.

    .venv/bin/python benchmarks/bench_explorer_server.py [--sessions 10] [--serial 100]
                                                         [--model default]

The server is `poppet explore --port 0 --no-browser` in its own process, on the model of
$ARTIFACTS_DIR (none: the exact figures only). The first pass has cold caches (every session
the same nominal design: the shared caches serve the later ones), as a team opening the
same link would."""
from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def start(model: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "poppet", "explore", "--port", "0",
                             "--no-browser", "--model", model], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t0 = time.monotonic()
    for line in proc.stdout:
        m = re.search(r"serving (http://\S+)", line)
        if m:
            return proc, m.group(1)
        if time.monotonic() - t0 > 120:
            break
    proc.kill()
    raise SystemExit("the explorer did not start")


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


READY = {"events": [{"kind": "MessageSent", "msg_type": "bokeh_event",
                     "msg_data": {"type": "event", "name": "document_ready",
                                  "values": {"type": "map"}}}]}


async def _session(url: str) -> tuple[float, float]:
    """Seconds from the websocket's opening to the server's reply holding the document with
    the predicted numbers, and to the stability map that follows once the page says it is
    shown (Bokeh's document_ready, as BokehJS sends it). A raw client (Bokeh's protocol:
    ACK, PULL-DOC-REQ, PATCH-DOC, the replies' frames) that does not build the document's
    models: Bokeh's own Python client spends about 0.7 s per page doing that, which a browser
    does in its own process."""
    from bokeh.util.token import generate_jwt_token, generate_session_id
    from tornado.websocket import websocket_connect

    ws_url = url.replace("http://", "ws://").rstrip("/") + "/ws"
    t0 = time.perf_counter()
    token = generate_jwt_token(generate_session_id())
    conn = await websocket_connect(ws_url, subprotocols=["bokeh", token],
                                   max_message_size=64 * 1024 * 1024)
    try:
        async def message() -> tuple[dict, str]:
            header = json.loads(await conn.read_message())
            await conn.read_message()  # metadata
            content = await conn.read_message()
            for _ in range(2 * header.get("num_buffers", 0)):
                await conn.read_message()  # buffer header and payload
            return header, content

        async def send(msgid: str, msgtype: str, content: dict) -> None:
            for frame in (json.dumps({"msgid": msgid, "msgtype": msgtype}), "{}",
                          json.dumps(content)):
                await conn.write_message(frame)

        header, _ = await message()
        if header["msgtype"] != "ACK":
            raise RuntimeError(f"the server answered {header['msgtype']}, not ACK")
        await send("1", "PULL-DOC-REQ", {})
        while True:
            header, content = await message()
            if header["msgtype"] == "PULL-DOC-REPLY":
                break
        if not re.search(r'data-key=(\\\\?"|&quot;)margin', content):
            raise RuntimeError("the pulled document has no predictions")
        numbers = time.perf_counter() - t0
        await send("2", "PATCH-DOC", READY)
        while True:
            header, content = await message()
            if header["msgtype"] == "PATCH-DOC" and "off-stop points" in content:
                return numbers, time.perf_counter() - t0
    finally:
        conn.close()


def sessions(url: str, n: int) -> list[tuple[float, float]]:
    """n sessions opened at once (one client thread, asyncio): (numbers, map) seconds each."""
    async def run():
        return await asyncio.wait_for(asyncio.gather(*(_session(url) for _ in range(n))),
                                      300)
    return list(asyncio.run(run()))


def one_session(url: str) -> tuple[float, float]:
    return sessions(url, 1)[0]


def p95(xs: list[float]) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(0.95 * (len(xs) - 1))))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=10)
    ap.add_argument("--serial", type=int, default=100)
    ap.add_argument("--model", default="default")
    args = ap.parse_args()
    proc, url = start(args.model)
    try:
        one_session(url)  # warm: the imports and the model's first call
        base = rss_mb(proc.pid)
        for label in ("concurrent, first", "concurrent, again"):
            t0 = time.perf_counter()
            both = sessions(url, args.sessions)
            numbers, maps = [b[0] for b in both], [b[1] for b in both]
            print(f"{args.sessions} {label}: time to the numbers median "
                  f"{statistics.median(numbers):.2f} s, p95 {p95(numbers):.2f} s, max "
                  f"{max(numbers):.2f} s; to the stability map median "
                  f"{statistics.median(maps):.2f} s, p95 {p95(maps):.2f} s "
                  f"({time.perf_counter() - t0:.1f} s wall)", flush=True)
        serial, mem = [], []
        for k in range(args.serial):
            serial.append(one_session(url)[0])
            if (k + 1) % max(1, args.serial // 5) == 0:
                mem.append(rss_mb(proc.pid))
        print(f"{args.serial} sessions one after another: median {statistics.median(serial):.2f}"
              f" s, p95 {p95(serial):.2f} s; resident memory {base:.0f} MB after the warm-up, "
              + ", ".join(f"{m:.0f}" for m in mem) + f" MB along the way (ratio "
              f"{mem[-1] / base:.2f})")
    finally:
        proc.terminate()
        proc.wait(10)
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    sys.exit(main())
