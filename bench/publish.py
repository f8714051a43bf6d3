#!/usr/bin/env python3
"""Writes a bench script's table into docs/benchmarks.md.

    <table on standard input> | python3 bench/publish.py NAME

replaces what lies between `<!-- bench/NAME.sh: begin -->` and `<!-- bench/NAME.sh: end -->`
with a line naming the date, the machine and the commit, then the table; the prose around
the markers is left as it is. A missing marker pair is an error, so a renamed section is
noticed instead of silently not updated. Set BENCH_PUBLISH=0 to print only.
"""

import datetime
import os
import pathlib
import platform
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "benchmarks.md"


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo", encoding="utf-8"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    memory = ""
    try:
        for line in open("/proc/meminfo", encoding="utf-8"):
            if line.startswith("MemTotal"):
                memory = f", {int(line.split()[1]) / 2**20:.0f} GiB"
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores of {model}{memory}, {platform.system()} {platform.release()}"


def commit() -> str:
    try:
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            # Prose and what the bench scripts write themselves do not change a measurement.
            ["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no", "--",
             ".", ":!*.md", ":!docs/figures"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()
        return head + (" with uncommitted changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown commit"


def main() -> int:
    if len(sys.argv) != 2 or not re.fullmatch(r"[a-z0-9-]+", sys.argv[1]):
        print(__doc__, file=sys.stderr)
        return 2
    name = sys.argv[1]
    table = sys.stdin.read().strip("\n")
    if not table:
        print(f"bench/publish.py: no table from bench/{name}.sh; nothing written", file=sys.stderr)
        return 1
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    stamp = f"_Written by `bash bench/{name}.sh` on {now}: {machine()}; commit {commit()}._"
    body = f"{stamp}\n\n{table}\n"
    if os.environ.get("BENCH_PUBLISH") == "0":
        print(body)
        return 0
    begin, end = f"<!-- bench/{name}.sh: begin -->", f"<!-- bench/{name}.sh: end -->"
    page = PAGE.read_text(encoding="utf-8")
    start, stop = page.find(begin), page.find(end)
    if start < 0 or stop < start:
        print(f"bench/publish.py: {PAGE} has no '{begin}' ... '{end}' section", file=sys.stderr)
        return 1
    page = page[: start + len(begin)] + "\n" + body + page[stop:]
    PAGE.write_text(page, encoding="utf-8")
    print(f"wrote the bench/{name}.sh section of {PAGE.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
