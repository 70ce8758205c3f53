#!/usr/bin/python3
"""Prints a study.csv (bench/policy_study.sh) as a markdown table of the
speed-up of each policy over A1, beside the paper's 100-image figures
(../shared/reference/paper_fig2_overall_speedup_100_images.csv) where the
paper has the same workload, image type and camera."""
import csv
import sys
from collections import defaultdict

study = sys.argv[1]
paper_csv = sys.argv[2] if len(sys.argv) > 2 else None

paper = {}
if paper_csv:
    with open(paper_csv) as f:
        for row in csv.DictReader(f):
            for camera, column in (("cinema", "cinema"), ("inverse-cinema", "inverse_cinema")):
                paper[(row["workload"], row["image_type"], camera, row["algorithm"])] = row[column]

rows = defaultdict(dict)
with open(study) as f:
    for r in csv.DictReader(f):
        key = (r["ranks"], r["workload"], r["camera"], r["resolution"], r["image_type"])
        rows[key][r["policy"]] = r

policies = ["render-then-composite", "multi-composite", "no-gather", "pipelined", "adaptive"]
alg = {"render-then-composite": "2", "multi-composite": "3", "no-gather": "4"}
print("| P | workload | camera | resolution | type | A1 s | " +
      " | ".join(f"{p} (paper)" if p in alg else p for p in policies) + " |")
print("|" + "---|" * (6 + len(policies)))
for key in sorted(rows):
    ranks, workload, camera, resolution, itype = key
    r = rows[key]
    cells = []
    for p in policies:
        if p not in r:
            cells.append("")
            continue
        s = f"{float(r[p]['speedup_over_first']):.2f}x"
        if p in alg and (workload, itype, camera, alg[p]) in paper:
            s += f" ({paper[(workload, itype, camera, alg[p])]}x)"
        cells.append(s)
    a1 = float(r["traditional"]["total_seconds"]) if "traditional" in r else float("nan")
    print(f"| {ranks} | {workload} | {camera} | {resolution} | {itype} | {a1:.2f} | " +
          " | ".join(cells) + " |")
