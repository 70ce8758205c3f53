#!/usr/bin/python3
"""The tables of bench/throughput.sh: medians over its rounds, per policy, of
the end-to-end seconds per image (run.json's total_seconds / images, every
image written) and its shares, beside the bounds (bare Embree on the same
rays, the encoder on the same pixels). Writes rounds.csv (every measurement),
results.csv and bounds.csv (the medians) and table.md into OUT, and prints
table.md.

    /usr/bin/python3 bench/throughput_table.py OUT ROUNDS POLICY...

Definitions (every figure comes from the files of the rounds):
- render, composite, gather, write: run.json's *_seconds (busy time of the
  tasks of that kind, summed over a rank's tasks, max over ranks) per image;
  the share is of total_seconds. Tasks overlap (ranks run in parallel, and a
  rank's write can run beside another's render), so shares need not add up.
- MB/s written: the bytes of the database's image files over the write busy
  time summed over the ranks that wrote (per_rank write_seconds): the rate of
  one writer, comparable with encode_rate's (one thread). MB = 10^6 bytes.
- write ratio: the encoder's MB/s into a tmpfs over the MB/s written.
- render ratio: bare Embree s/image over the Renderer's s/image on the same
  rank block, one thread (bare_rays); the target is at least 0.9.
- core-time bound: the core time one image needs, over the 2 cores: bare
  Embree on both rank blocks plus one encode (compositing left out), / 2.
- pvbatch (when the rounds have pvbatch.json, PVBATCH=1): ParaView on the
  same job, s/image of SaveScreenshot over the views (render, IceT, read
  back, PNG) and of Render() alone.
"""
import csv
import json
import os
import statistics
import sys

out, rounds, policies = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
IMAGE_EXTENSIONS = (".png", ".exr")


def load(path):
    with open(path) as f:
        return json.load(f)


def image_bytes(db):
    names = [n for n in os.listdir(db) if n.endswith(IMAGE_EXTENSIONS) and not n.startswith(".")]
    return len(names), sum(os.path.getsize(os.path.join(db, n)) for n in names)


def figures(run, db):
    images = run["images"]
    files, size = image_bytes(db)
    if files != images:
        sys.exit(f"{db}: {files} image files for {images} images")
    writers = sum(r["write_seconds"] for r in run["per_rank"])
    return {
        "images": images,
        "total_seconds": run["total_seconds"],
        "setup_seconds": run["setup_seconds"],
        "seconds_per_image": run["total_seconds"] / images,
        "render_seconds_per_image": run["render_seconds"] / images,
        "composite_seconds_per_image": run["composite_seconds"] / images,
        "gather_seconds_per_image": run["gather_seconds"] / images,
        "write_seconds_per_image": run["write_seconds"] / images,
        "render_share": run["render_seconds"] / run["total_seconds"],
        "composite_share": run["composite_seconds"] / run["total_seconds"],
        "gather_share": run["gather_seconds"] / run["total_seconds"],
        "write_share": run["write_seconds"] / run["total_seconds"],
        "image_file_bytes": size,
        "file_bytes_per_image": size / images,
        "writer_seconds": writers,
        "megabytes_per_second_written": size / writers / 1e6 if writers > 0 else float("nan"),
        "per_rank_render_seconds": [r["render_seconds"] for r in run["per_rank"]],
        "per_rank_triangles": [r["triangles"] for r in run["per_rank"]],
        "batch_size": run.get("batch_size"),
        "run_minor_page_faults": run.get("run_minor_page_faults"),
    }


rows = []  # one per round, policy and mode
bare, encode = [], []
for r in range(1, rounds + 1):
    d = os.path.join(out, f"round{r}")
    for p in policies:
        for mode, db in (("steady", os.path.join(d, "steady", f"{p}.cdb")),
                         ("cold", os.path.join(d, "cold", f"{p}.cdb"))):
            f = figures(load(os.path.join(db, "run.json")), db)
            rows.append({"round": r, "policy": p, "mode": mode, **f})
    bare.append([load(os.path.join(d, f"bare_rays{rank}.json")) for rank in (0, 1)])
    encode.append(load(os.path.join(d, "encode_rate.json")))
pvbatch = [load(os.path.join(out, f"round{r}", "pvbatch.json")) for r in range(1, rounds + 1)
           if os.path.exists(os.path.join(out, f"round{r}", "pvbatch.json"))]

scalar_fields = [k for k, v in rows[0].items() if isinstance(v, (int, float)) and k != "round"]
with open(os.path.join(out, "rounds.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["round", "policy", "mode"] + scalar_fields)
    for row in rows:
        w.writerow([row["round"], row["policy"], row["mode"]] + [row[k] for k in scalar_fields])


def med(policy, mode, field):
    return statistics.median(x[field] for x in rows if x["policy"] == policy and x["mode"] == mode)


def spread(policy, mode, field):
    v = [x[field] for x in rows if x["policy"] == policy and x["mode"] == mode]
    return min(v), max(v)


encoder_mbs = statistics.median(e["megabytes_per_second"] for e in encode)
encoder_s = statistics.median(e["seconds_per_image"] for e in encode)
encoder_bytes = statistics.median(e["encoded_bytes_per_image"] for e in encode)
first = rows[0]
run0 = load(os.path.join(out, "round1", "steady", f"{policies[0]}.cdb", "run.json"))

results = []
for p in policies:
    r = {"policy": p}
    for field in scalar_fields:
        r["steady_" + field] = med(p, "steady", field)
        r["cold_" + field] = med(p, "cold", field)
    lo, hi = spread(p, "steady", "seconds_per_image")
    r["steady_seconds_per_image_min"], r["steady_seconds_per_image_max"] = lo, hi
    r["write_ratio"] = encoder_mbs / r["steady_megabytes_per_second_written"]
    results.append(r)
with open(os.path.join(out, "results.csv"), "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(results[0].keys()))
    w.writeheader()
    w.writerows(results)

# Bounds, per rank: bare_rays' two timings, and the no-gather steady run's own
# render time of that rank's block.
ng = [x for x in rows if x["policy"] == "no-gather" and x["mode"] == "steady"]
bounds = []
for rank in (0, 1):
    b = statistics.median(x[rank]["bare_seconds_per_image"] for x in bare)
    rr = statistics.median(x[rank]["renderer_seconds_per_image"] for x in bare)
    in_run = (statistics.median(x["per_rank_render_seconds"][rank] / x["images"] for x in ng)
              if ng else float("nan"))
    bounds.append({"rank": rank, "triangles": bare[0][rank]["triangles"],
                   "hit_share": bare[0][rank]["hit_share"],
                   "bare_seconds_per_image": b, "renderer_seconds_per_image": rr,
                   "render_ratio": b / rr, "no_gather_render_seconds_per_image": in_run,
                   "bare_over_no_gather_render": b / in_run})
with open(os.path.join(out, "bounds.csv"), "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(bounds[0].keys()) + ["encoder_seconds_per_image",
                                                               "encoder_megabytes_per_second",
                                                               "encoder_bytes_per_image"])
    w.writeheader()
    for b in bounds:
        w.writerow({**b, "encoder_seconds_per_image": encoder_s,
                    "encoder_megabytes_per_second": encoder_mbs,
                    "encoder_bytes_per_image": encoder_bytes})


def ms(s):
    return f"{1e3 * s:.1f}"


def pct(x):
    return f"{100 * x:.0f} %"


lines = []
lines.append(f"{run0['images']} {run0['camera']} views at {run0['resolution']}, "
             f"{run0['image_type']}, {run0['ranks']} ranks x {run0['threads_per_rank']} thread, "
             f"{sum(first['per_rank_triangles']):,} triangles "
             f"({', '.join(f'{t:,}' for t in first['per_rank_triangles'])} per rank), "
             f"median of {rounds} round{'s' if rounds > 1 else ''}, every image written.")
lines.append("")
lines.append("| policy | ms/image (min-max) | cold ms/image (+ setup s) | render ms (share) | "
             "composite ms (share) | gather ms (share) | write ms (share) | MB/s written | "
             "write ratio | KiB/image |")
lines.append("|---|---|---|---|---|---|---|---|---|---|")
for r in results:
    lines.append(
        f"| {r['policy']} | {ms(r['steady_seconds_per_image'])} "
        f"({ms(r['steady_seconds_per_image_min'])}-{ms(r['steady_seconds_per_image_max'])}) | "
        f"{ms(r['cold_seconds_per_image'])} (+ {r['cold_setup_seconds']:.2f}) | "
        f"{ms(r['steady_render_seconds_per_image'])} ({pct(r['steady_render_share'])}) | "
        f"{ms(r['steady_composite_seconds_per_image'])} ({pct(r['steady_composite_share'])}) | "
        f"{ms(r['steady_gather_seconds_per_image'])} ({pct(r['steady_gather_share'])}) | "
        f"{ms(r['steady_write_seconds_per_image'])} ({pct(r['steady_write_share'])}) | "
        f"{r['steady_megabytes_per_second_written']:.0f} | {r['write_ratio']:.2f} | "
        f"{r['steady_file_bytes_per_image'] / 1024:.0f} |")
lines.append("")
lines.append("ms/image = total_seconds / images of the steady run (--repeat 2, the second); cold = "
             "a run of its own (--repeat 1), setup (BVH, codec load, first touch) apart. Phase "
             "columns: busy time per image, max over ranks, share of the total (phases overlap). "
             "MB/s written: file bytes over the writers' summed write time; write ratio = the "
             "encoder's MB/s below over it.")
lines.append("")
lines.append("| rank | triangles | rays hit | bare Embree ms/image | Renderer ms/image | "
             "render ratio | no-gather run: render ms/image | bare / in-run |")
lines.append("|---|---|---|---|---|---|---|---|")
for b in bounds:
    lines.append(f"| {b['rank']} | {b['triangles']:,} | {pct(b['hit_share'])} | "
                 f"{ms(b['bare_seconds_per_image'])} | {ms(b['renderer_seconds_per_image'])} | "
                 f"{b['render_ratio']:.2f} | {ms(b['no_gather_render_seconds_per_image'])} | "
                 f"{b['bare_over_no_gather_render']:.2f} |")
lines.append("")
lines.append(f"Encoder (write_image into a tmpfs, 1 thread, the no-gather database's images): "
             f"{ms(encoder_s)} ms/image, {encoder_mbs:.0f} MB/s, "
             f"{encoder_bytes / 1024:.0f} KiB/image.")
bound = (bounds[0]["bare_seconds_per_image"] + bounds[1]["bare_seconds_per_image"] +
         encoder_s) / 2
by_policy = {r["policy"]: r for r in results}
versus = ", ".join(f"{p} {by_policy[p]['steady_seconds_per_image'] / bound:.2f}"
                   for p in ("no-gather", "pipelined") if p in by_policy)
lines.append(f"Core-time bound (bare Embree on both blocks + one encode, over 2 cores): "
             f"{ms(bound)} ms/image; steady / bound: {versus}.")
if pvbatch:
    shot = statistics.median(x["screenshot_seconds_per_image"] for x in pvbatch)
    alone = statistics.median(x["render_seconds_per_image"] for x in pvbatch)
    lo = min(x["screenshot_seconds_per_image"] for x in pvbatch)
    hi = max(x["screenshot_seconds_per_image"] for x in pvbatch)
    size = statistics.median(x["png_bytes_per_image"] for x in pvbatch)
    ng_s = by_policy["no-gather"]["steady_seconds_per_image"] if "no-gather" in by_policy else 0
    lines.append(f"pvbatch ({pvbatch[0]['ranks']} ranks, {pvbatch[0]['triangles']:,} triangles, "
                 f"median of {len(pvbatch)}): {ms(shot)} ms/image with every PNG written "
                 f"({ms(lo)}-{ms(hi)}; {size / 1024:.0f} KiB/image), of which Render() alone "
                 f"{ms(alone)} ms/image; no-gather is {shot / ng_s:.1f}x faster.")
if not all(e["tmpfs"] for e in encode):
    lines.append("Warning: the encoder's directory was not a tmpfs in some rounds: the disk is "
                 "in its figure.")
table = "\n".join(lines) + "\n"
with open(os.path.join(out, "table.md"), "w") as f:
    f.write(table)
print(table, end="")
print(f"\nwrote {out}/table.md, results.csv, bounds.csv, rounds.csv", file=sys.stderr)
