#!/usr/bin/python3
"""Where a replay's prediction differs from the run it predicts, task by task.

Usage: /usr/bin/python3 bench/replay_validation_breakdown.py MEASURED.json PREDICTED.json

MEASURED is the Chrome trace of a real run (`render --trace`), PREDICTED the simulated
trace of the same policy (`replay A1-TRACE --policy P --trace-out`). Prints, per rank and
task kind, the tasks' count, their summed wall time on both sides, and the time the rank's
worker and communication thread were idle inside the run; then, for the collectives, the
measured thread CPU time (`tdur`, when the trace has it) against their wall time: the share
of a core a collective took.
"""

import json
import sys
from collections import defaultdict


def load(path):
    with open(path, encoding="utf-8") as f:
        t = json.load(f)
    events = [e for e in t["traceEvents"] if e.get("ph") == "X"]
    return t.get("cinesched", {}), events


def per_rank_kind(events):
    sums = defaultdict(lambda: [0, 0.0, 0.0])  # (rank, kind) -> count, wall s, cpu s
    end = defaultdict(float)
    for e in events:
        s = sums[(e["pid"], e["cat"])]
        s[0] += 1
        s[1] += e["dur"] * 1e-6
        s[2] += e.get("tdur", 0) * 1e-6
        end[e["pid"]] = max(end[e["pid"]], (e["ts"] + e["dur"]) * 1e-6)
    return sums, end


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    _, measured = load(argv[1])
    _, predicted = load(argv[2])
    m, m_end = per_rank_kind(measured)
    p, p_end = per_rank_kind(predicted)
    t0 = min(e["ts"] for e in measured) * 1e-6
    print("| rank | kind | tasks | measured s | predicted s | predicted - measured |")
    print("|---|---|---|---|---|---|")
    for key in sorted(set(m) | set(p)):
        a, b = m.get(key, [0, 0.0, 0.0]), p.get(key, [0, 0.0, 0.0])
        print(f"| {key[0]} | {key[1]} | {a[0]} | {a[1]:.4f} | {b[1]:.4f} | {b[1] - a[1]:+.4f} |")
    for rank in sorted(m_end):
        print(f"| {rank} | end of run | | {m_end[rank] - t0:.4f} | {p_end.get(rank, 0):.4f} | "
              f"{p_end.get(rank, 0) - (m_end[rank] - t0):+.4f} |")
    if any("tdur" in e for e in measured):
        print("\n| rank | collective kind | wall s | thread CPU s | CPU / wall |")
        print("|---|---|---|---|---|")
        for (rank, kind), (n, wall, cpu) in sorted(m.items()):
            if kind in ("composite", "multi_composite", "gather") and wall > 0:
                print(f"| {rank} | {kind} | {wall:.4f} | {cpu:.4f} | {cpu / wall:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
