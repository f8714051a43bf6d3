"""Resamples a demonstration set's strokes to a new rate by linear interpolation.

Robots record joint states at 500 Hz-1 kHz; the shipped sets are 100 Hz. Each stroke keeps
its first and last time stamp and gets samples every 1/rate s in between (plus the last), so
the set's shape and timing are unchanged and only the density grows. Pen-up moves are
dropped (learning reads only the strokes' times; transitions come from stroke ends).

    python resample.py IN.json OUT.json --rate 1000
"""

import argparse
import json

import numpy as np


def resample_stroke(stroke, rate):
    t = np.asarray(stroke["t"], dtype=float)
    xy = np.asarray(stroke["xy"], dtype=float)
    steps = int(np.floor((t[-1] - t[0]) * rate + 1e-9))
    grid = t[0] + np.arange(steps + 1) / rate
    if grid[-1] < t[-1] - 1e-12:
        grid = np.append(grid, t[-1])
    cols = [np.interp(grid, t, xy[:, d]) for d in range(xy.shape[1])]
    return {
        "t": [round(v, 6) for v in grid.tolist()],
        "xy": [[round(float(c[i]), 7) for c in cols] for i in range(len(grid))],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("input")
    parser.add_argument("output")
    parser.add_argument("--rate", type=float, required=True, help="samples per second (Hz)")
    args = parser.parse_args()
    with open(args.input, encoding="utf-8") as f:
        data = json.load(f)
    for demo in data["demos"]:
        demo["strokes"] = [resample_stroke(s, args.rate) for s in demo["strokes"]]
        demo.pop("pen_up", None)
    data["rate_hz"] = args.rate
    data.pop("reference", None)
    with open(args.output, "w", encoding="utf-8") as f:
        json.dump(data, f, ensure_ascii=False, separators=(",", ":"))


if __name__ == "__main__":
    main()
