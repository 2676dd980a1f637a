"""The explorer as a server: N concurrent sessions, each a websocket client (Bokeh's
`pull_session`, what a browser tab does first) that opens a session and pulls its document;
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
import os
import re
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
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


def one_session(url: str) -> float:
    """Seconds from the request to a pulled document that shows the predictions."""
    import panel.models  # noqa: F401 - the client must know Panel's model types
    from bokeh.client import pull_session

    t0 = time.perf_counter()
    with pull_session(url=url) as session:
        text = " ".join(str(getattr(m, "text", "")) for m in session.document.models
                        if type(m).__name__ == "HTML")
        if 'data-key="margin' not in text.replace("&quot;", '"'):
            raise RuntimeError("the pulled document has no predictions")
        return time.perf_counter() - t0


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
            with ThreadPoolExecutor(args.sessions) as pool:
                times = list(pool.map(lambda _: one_session(url), range(args.sessions)))
            print(f"{args.sessions} {label}: time to the numbers median "
                  f"{statistics.median(times):.2f} s, p95 {p95(times):.2f} s, max "
                  f"{max(times):.2f} s ({time.perf_counter() - t0:.1f} s wall)", flush=True)
        serial, mem = [], []
        for k in range(args.serial):
            serial.append(one_session(url))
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
