"""Times a learning job through the server: from the POST that submits it to the moment its
state reads `succeeded` (polled every 2 ms), on a fresh `quill-server serve` (SQLite, one
worker, Zenoh off) holding one demonstration set.

    python server_job.py QUILL_SERVER DEMOS.json [--jobs 5]

Prints each job's milliseconds and their median.
"""

import argparse
import json
import socket
import statistics
import subprocess
import tempfile
import time
import urllib.request


def request(method, url, body=None):
    data = None if body is None else body.encode()
    req = urllib.request.Request(url, data=data, method=method, headers={"content-type": "application/json"})
    with urllib.request.urlopen(req) as response:
        text = response.read()
    try:
        return json.loads(text)
    except ValueError:
        return text.decode()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("binary")
    parser.add_argument("demos")
    parser.add_argument("--jobs", type=int, default=5)
    args = parser.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    base = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory() as data_dir:
        server = subprocess.Popen(
            [args.binary, "serve", "--listen", f"127.0.0.1:{port}", "--data-dir", data_dir,
             "--zenoh", "off", "--workers", "1"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            for _ in range(500):
                try:
                    request("GET", base + "/healthz")
                    break
                except OSError:
                    time.sleep(0.01)
            skill = request("POST", base + "/v1/skills", json.dumps({"name": "scale"}))["id"]
            with open(args.demos, encoding="utf-8") as f:
                request("POST", f"{base}/v1/skills/{skill}/demos", f.read())
            times = []
            for _ in range(args.jobs):
                started = time.perf_counter()
                job = request("POST", f"{base}/v1/skills/{skill}/jobs", "{}")["id"]
                while True:
                    state = request("GET", f"{base}/v1/jobs/{job}")["state"]
                    if state in ("succeeded", "failed", "cancelled"):
                        break
                    time.sleep(0.002)
                elapsed = (time.perf_counter() - started) * 1e3
                if state != "succeeded":
                    raise SystemExit(f"job {job} {state}")
                times.append(elapsed)
                print(f"job {job}: {elapsed:.0f} ms")
            print(f"median from submission to succeeded: {statistics.median(times):.0f} ms")
        finally:
            server.terminate()
            server.wait()


if __name__ == "__main__":
    main()
