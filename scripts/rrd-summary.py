"""Summarise an .rrd with rerun's own reader (rerun-sdk 0.36.3): one JSON object mapping each
entity path to its total row count, whether it is static, and its timelines.

Usage: python scripts/rrd-summary.py FILE.rrd
"""
import json
import re
import sys

import rerun.experimental as rrx

LINE = re.compile(r"^(\S+)\s+rows=(\d+)\s+static=(True|False)\s+timelines=\[(.*?)\]")

summary = {}
for line in rrx.RrdReader(sys.argv[1]).store().summary().splitlines():
    match = LINE.match(line.strip())
    if not match:
        continue
    path, rows, static, timelines = match.groups()
    entry = summary.setdefault(path, {"rows": 0, "static": static == "True", "timelines": []})
    entry["rows"] += int(rows)
    for timeline in re.findall(r"'([^']+)'", timelines):
        if timeline not in entry["timelines"]:
            entry["timelines"].append(timeline)
json.dump(summary, sys.stdout, indent=1, sort_keys=True)
