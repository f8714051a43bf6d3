#!/usr/bin/env python3
"""Score a learned skill against its own demonstrations (no clean reference needed):

    spread.py DEMOS.json SKILL.json [--field rollout|gmr] [--demos 0,1,...]

spread ratio: the mean over demos of score.py's symmetric closest-point distance between the
    learned path and that demo, over the mean of that distance across pairs of demos (below 1:
    the path lies closer to the demos than they lie to each other; a path through their
    middle is about 0.7).
end error: the distance from the learned path's end to the demos' mean end, in % of the
    diagonal of the demos' bounding box.
Both per stroke, then averaged over strokes. The demos scored are the skill's
`selection.used` when it has one (a mixed set is scored against the motion that was
learned), or those of --demos. Prints one JSON object.
"""
import argparse
import itertools
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from score import sym_mm, pts  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("demos")
    ap.add_argument("skill")
    ap.add_argument("--field", choices=["rollout", "gmr"], default="rollout")
    ap.add_argument("--demos", dest="use", default=None)
    a = ap.parse_args()
    demos = json.load(open(a.demos))["demos"]
    skill = json.load(open(a.skill))
    if a.use:
        used = [int(i) for i in a.use.split(",")]
    elif isinstance(skill.get("selection"), dict):
        used = skill["selection"]["used"]
    else:
        used = list(range(len(demos)))
    rows = []
    for k, s in enumerate(skill["strokes"]):
        path = np.asarray(s["rollout"]["p"] if a.field == "rollout" else s["gmr"]["mean"], float)[:, :2]
        ds = [np.asarray(pts(demos[i]["strokes"][k]), float)[:, :2] for i in used]
        to_demos = float(np.mean([sym_mm(path, d) for d in ds]))
        pairs = float(np.mean([sym_mm(x, y) for x, y in itertools.combinations(ds, 2)])) if len(ds) > 1 else float("nan")
        allp = np.vstack(ds)
        diag = float(np.linalg.norm(allp.max(axis=0) - allp.min(axis=0)))
        end = np.mean([d[-1] for d in ds], axis=0)
        rows.append({"to_demos_mm": to_demos, "pairs_mm": pairs, "ratio": to_demos / pairs,
                     "end_pct": 100.0 * float(np.linalg.norm(path[-1] - end)) / diag})
    print(json.dumps({"used": used, "strokes": rows, "summary": {
        "ratio": float(np.mean([r["ratio"] for r in rows])),
        "end_pct": float(np.mean([r["end_pct"] for r in rows]))}}))


if __name__ == "__main__":
    main()
