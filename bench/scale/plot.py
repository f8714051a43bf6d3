"""Plots bench/scale.sh's rows (log-log: learn time against samples) and prints the growth
exponents, the slopes of log(time) against log(samples) over each series.

    python plot.py ROWS OUT.png

ROWS: lines of `series label samples quill_ms quill_kb peer_ms peer_kb` ("-" where the peer
was not run).
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    rows = [line.split() for line in open(sys.argv[1]) if line.strip()]
    series = {}
    for s, label, samples, q_ms, _q_kb, p_ms, _p_kb in rows:
        series.setdefault(s, []).append((label, int(samples), float(q_ms), None if p_ms == "-" else float(p_ms)))
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    styles = {"demos": ("tab:blue", "o", "demos of yong (3-300)"), "rate": ("tab:green", "s", "10 demos at 100 Hz-1 kHz")}
    for name, (colour, marker, text) in styles.items():
        points = series.get(name, [])
        if not points:
            continue
        x = np.array([p[1] for p in points], float)
        q = np.array([p[2] for p in points])
        slope = np.polyfit(np.log(x), np.log(q), 1)[0]
        print(f"quill growth exponent, {text}: {slope:.2f}")
        ax.loglog(x, q, marker=marker, color=colour, label=f"Quill, {text} (slope {slope:.2f})")
        for label, xi, qi, _ in points:
            ax.annotate(label, (xi, qi), textcoords="offset points", xytext=(4, -10), fontsize=7, color=colour)
        peer = [(p[1], p[3]) for p in points if p[3] is not None]
        if peer:
            px = np.array([p[0] for p in peer], float)
            py = np.array([p[1] for p in peer])
            ps = np.polyfit(np.log(px), np.log(py), 1)[0]
            print(f"peer growth exponent, {text}: {ps:.2f}")
            ax.loglog(px, py, marker=marker, color=colour, linestyle="--", alpha=0.6,
                      label=f"peer K=5, {text} (slope {ps:.2f})")
    ax.set_xlabel("samples in the set")
    ax.set_ylabel("learn time (ms): Quill whole process, peer in-process")
    ax.set_title("Learning at scale (bench/scale.sh)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(sys.argv[2])
    print(f"wrote {sys.argv[2]}")


if __name__ == "__main__":
    main()
