#!/usr/bin/env bash
# Replay against reality at 2 ranks: a trace recorded under A1 (traditional) predicts every
# policy's total; each policy is also run for real. Steady state on both sides: every run is
# the second of --repeat 2 (REPEAT), as an in situ code's later time steps are. ROUNDS rounds
# per configuration (default 3); the medians are compared. Prints a markdown table
# (predicted, measured, error), whether the policy adaptive picked measured within 5 % of the
# best, and writes out/replay_validation/results.csv. Each round's prediction is also set
# against the run measured in the same round (paired_error), and each error is split into
# the model's (self_error: a measured run replayed from its own trace as its own policy) and
# the machine's (render_drift: the same renders' CPU time in the measured run over the A1
# trace's).
#   bench/replay_validation.sh            (needs /usr/bin/python3; about 10 minutes)
# SET chooses the configurations:
#   main     (default) the six the model was developed on;
#   groups   three jobs with large errors on disturbed runs: budgeted explorable 512x384, the wavelet mesh at 512^2,
#            the slice at 384^2 (the model was tuned on these too);
#   heldout  jobs chosen and committed before their errors were seen, never tuned on: the
#            check that a model change holds beyond the jobs it was made on;
#   all      the three together.
# A configuration is "workload camera type WxH images [budget]"; workload "mesh" is the
# wavelet contour (MESH, default OUT/wavelet.ply, made once by build/bench/wavelet_mesh). LOCK=1 takes /work/cpu.lock
# exclusively around each round's runs (not around the replays), so a long set never holds
# the machine for more than one round.
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/env.sh
exe=${EXE:-build/tools/cinesched}
out=${OUT:-out/replay_validation}
rounds=${ROUNDS:-3}
repeat=${REPEAT:-2}
set_name=${SET:-main}
mkdir -p "$out"
main=(
  "imbalanced inverse-cinema static 512x512 40"
  "imbalanced cinema explorable 512x512 40"
  "balanced cinema static 1024x1024 20"
  "isosurface inverse-cinema static 512x512 40"
  "slice cinema explorable 512x512 40"
  "imbalanced inverse-cinema static 1024x1024 20"
)
groups=(
  "isosurface cinema explorable 512x384 30 45MiB"
  "mesh cinema static 512x512 20"
  "slice surface static 384x384 24"
)
heldout=(
  "balanced surface explorable 384x512 24 40MiB"
  "mesh inverse-cinema explorable 512x384 20"
  "imbalanced cinema static 640x480 30 24MiB"
  "isosurface surface static 512x512 30"
)
case $set_name in
  main) configs=("${main[@]}") ;;
  groups) configs=("${groups[@]}") ;;
  heldout) configs=("${heldout[@]}") ;;
  all) configs=("${main[@]}" "${groups[@]}" "${heldout[@]}") ;;
  *) echo "SET='$set_name' (allowed: main, groups, heldout, all)" >&2; exit 2 ;;
esac
# CONFIGS="workload camera type WxH images;..." replaces the list (a quick look at one).
if [ -n "${CONFIGS:-}" ]; then IFS=';' read -r -a configs <<<"$CONFIGS"; fi
: >"$out/rows.jsonl"
for c in "${configs[@]}"; do
  read -r workload camera type res images budget <<<"$c"
  name="$workload-$camera-$type-$res-$images${budget:+-$budget}"
  if [ "$workload" = mesh ]; then
    mesh=${MESH:-$out/wavelet.ply}
    [ -s "$mesh" ] || build/bench/wavelet_mesh --out "$mesh" >/dev/null
    workload=mesh:$mesh
  fi
  args=(--workload "$workload" --camera "$camera" --type "$type" --resolution "$res"
    --images "$images" --cells 64 --repeat "$repeat" ${budget:+--budget "$budget"})
  echo "== $name" >&2
  for r in $(seq "$rounds"); do
    d="$out/$name/round$r"
    # PREDICT_ONLY=1: replay the traces an earlier run recorded (another model, same runs).
    if [ -z "${PREDICT_ONLY:-}" ]; then
      rm -rf "$d" && mkdir -p "$d"
      ${LOCK:+flock -x /work/cpu.lock} bash -c '
        mpiexec -n 2 "$0" --log-level warn render "${@:2}" --policy traditional \
          --trace "$1/a1-trace.json" --out "$1/a1.cdb" >/dev/null
        mpiexec -n 2 "$0" --log-level warn render "${@:2}" --policy all --out "$1/all" \
          --trace "$1/all-trace.json" >/dev/null
        ' "$exe" "$d" "${args[@]}"
      echo "   round $r measured, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
    fi
    if [ ! -f "$d/a1-trace.json" ]; then
      echo "   round $r has no trace (its measurement failed): left out" >&2
      continue
    fi
    "$exe" replay "$d/a1-trace.json" --policy all --json >"$d/predicted.json"
    /usr/bin/python3 - "$d" "$name" "$r" "$exe" >>"$out/rows.jsonl" <<'EOF'
import functools, json, subprocess, sys, os
d, name, r, exe = sys.argv[1:]


@functools.lru_cache(maxsize=None)
def read_trace(trace):
    """A trace's JSON, read once for every figure taken from it (None: no such file)."""
    try:
        return json.load(open(trace))
    except OSError:
        return None


predicted = json.load(open(f"{d}/predicted.json"))
pred = {p["policy"]: p["total_seconds"] for p in predicted}
# What adaptive picks from the A1 trace (the replay's pick: the model under test)
replay_pick = {p["policy"]: p.get("policy_details", {}).get("chosen_policy", "")
               for p in predicted}.get("adaptive", "")
traced = json.load(open(f"{d}/a1.cdb/run.json"))["total_seconds"]  # the run the trace is of


def disturbed(trace):
    """The share of a run's time its busiest rank lost to something outside the run: its
    renders' wall time beyond their thread CPU time (tdur), less all the CPU time its own
    communication thread took (the one other thread of a rank with one worker, which the
    script runs). Renders only: they run on a core all their time, where a write also waits
    for the disk (fsync). A lower bound; None for a trace without CPU times."""
    t = read_trace(trace)
    if t is None:
        return None
    events = [e for e in t["traceEvents"] if e.get("ph") == "X"]
    if not events or any("tdur" not in e for e in events):
        return None
    lost, end = {}, 0.0
    for e in events:
        if e["cat"] == "write":
            continue
        lost[e["pid"]] = lost.get(e["pid"], 0.0) + (
            (e["dur"] - e["tdur"]) if e["cat"] == "render" else -e["tdur"])
        end = max(end, e["ts"] + e["dur"])
    return max(0.0, max(lost.values())) / end if end > 0 else None


def render_cpu(trace):
    """The renders' thread CPU time on the rank with the most of it (None without CPU
    times). Every policy renders the same images on the same ranks, so between two runs of
    one job this is the same work: their ratio is how much faster or slower the machine ran
    the same renders, which a model of the code cannot predict."""
    t = read_trace(trace)
    if t is None:
        return None
    per_rank = {}
    for e in t["traceEvents"]:
        if e.get("ph") == "X" and e.get("cat") == "render":
            if "tdur" not in e:
                return None
            per_rank[e["pid"]] = per_rank.get(e["pid"], 0.0) + e["tdur"]
    return max(per_rank.values()) if per_rank else None


def self_error(trace, policy):
    """Replay of the measured run's own trace as its own policy against its recorded time:
    the model's error when it is given the costs of the very run it predicts (its schedule,
    overlap and composite model alone, without the machine's drift between two runs)."""
    if not os.path.exists(trace):
        return None
    out = subprocess.run([exe, "replay", trace, "--policy", policy, "--json"],
                         capture_output=True, text=True)
    if out.returncode != 0:
        return None
    check = json.loads(out.stdout)[0].get("recorded_check")
    return check["error"] if check else None


traced_disturbed = disturbed(f"{d}/a1-trace.json")
traced_render = render_cpu(f"{d}/a1-trace.json")
for p in pred:
    if not os.path.exists(f"{d}/all/{p}.cdb/run.json"):
        continue  # a policy newer than the saved runs (PREDICT_ONLY)
    run = json.load(open(f"{d}/all/{p}.cdb/run.json"))
    picked = replay_pick
    measured_trace = f"{d}/all-trace.json.{p}.json"
    measured_render = render_cpu(measured_trace)
    drift = (measured_render / traced_render
             if measured_render and traced_render else None)
    print(json.dumps({"config": name, "round": int(r), "policy": p, "traced_a1": traced,
                      "predicted": pred[p], "measured": run["total_seconds"], "picked": picked,
                      "traced_disturbed": traced_disturbed,
                      "measured_disturbed": disturbed(measured_trace),
                      "render_drift": drift, "self_error": self_error(measured_trace, p)}))
EOF
  done
done
/usr/bin/python3 - "$out" <<'EOF'
import json, statistics, sys
out = sys.argv[1]
rows = [json.loads(l) for l in open(f"{out}/rows.jsonl")]
cells = {}
for r in rows:
    cells.setdefault((r["config"], r["policy"]), []).append(r)
# noise: how far the traced A1 run itself is from the A1 runs measured beside it
# lost: the most any round's measured run, or the A1 run its prediction came from, lost to
# other processes on the machine (see disturbed() above; blank without CPU times): a cell
# above 5 % compares the model with a disturbed measurement, not with the code.
errors, noise, quiet, pairs = [], {}, [], []


def lost(rs):
    values = [v for x in rs for v in (x.get("measured_disturbed"), x.get("traced_disturbed"))
              if v is not None]
    return max(values) if values else None


def median_of(rs, key):
    values = [x[key] for x in rs if x.get(key) is not None]
    return statistics.median(values) if values else None


with open(f"{out}/results.csv", "w") as csv:
    csv.write("config,policy,predicted_seconds,measured_seconds,error,a1_run_to_run,lost,"
              "self_error,render_drift,paired_error\n")
    print("| configuration | policy | predicted s | measured s | error | A1 run to run | lost |")
    print("|---|---|---|---|---|---|---|")
    for (config, policy), rs in cells.items():
        p = statistics.median(x["predicted"] for x in rs)
        m = statistics.median(x["measured"] for x in rs)
        if config not in noise:
            a1 = [x for x in rows if x["config"] == config and x["policy"] == "traditional"]
            t = statistics.median(x["traced_a1"] for x in a1)
            noise[config] = (t - statistics.median(x["measured"] for x in a1)) / t
        e = (p - m) / m
        errors.append(abs(e))
        worst = lost(rs)
        if worst is not None and worst <= 0.05:
            quiet.append(abs(e))
        shown = "" if worst is None else f"{100*worst:.0f} %"
        paired = statistics.median((x["predicted"] - x["measured"]) / x["measured"] for x in rs)
        pairs.append(abs(paired))
        own = median_of(rs, "self_error")
        drift = median_of(rs, "render_drift")
        csv.write(f"{config},{policy},{p:.4f},{m:.4f},{e:.4f},{noise[config]:.4f},"
                  f"{'' if worst is None else f'{worst:.4f}'},"
                  f"{'' if own is None else f'{own:.4f}'},"
                  f"{'' if drift is None else f'{drift:.4f}'},{paired:.4f}\n")
        print(f"| {config} | {policy} | {p:.3f} | {m:.3f} | {100*e:+.1f} % | "
              f"{100*noise[config]:+.1f} % | {shown} |")
print(f"\nmedian |error| {100*statistics.median(errors):.1f} %, "
      f"within 10 %: {sum(e <= 0.10 for e in errors)} of {len(errors)}")
# Medians of predicted and of measured totals pair different rounds: where this machine
# runs in two speed modes (the same run 0.39 or 0.53 s), they can land in different modes
# and differ by 20 % when every round's own prediction is within a few percent. Each round's
# prediction against the run measured in the same round, then the median over rounds, does
# not mix them.
print(f"each round's prediction against the same round's measured run, median over rounds: "
      f"median |error| {100*statistics.median(pairs):.1f} %, within 10 %: "
      f"{sum(e <= 0.10 for e in pairs)} of {len(pairs)}")
if quiet:
    print(f"over the {len(quiet)} cells no round of which lost more than 5 % to other "
          f"processes: median |error| {100*statistics.median(quiet):.1f} %, within 10 %: "
          f"{sum(e <= 0.10 for e in quiet)} of {len(quiet)}")
# Where an error comes from. A prediction from the A1 trace is wrong by two things: the
# model (what it makes of the costs it is given) and the machine (the same renders ran
# faster or slower in the measured run than in the A1 run the costs came from). The first is
# each measured run replayed from its own trace as its own policy (self_error); the second is
# the ratio of the renders' CPU time, the same images on the same ranks (render_drift). Per
# round, not per median: drift changes from round to round.
own = [(x["policy"], abs(x["self_error"])) for x in rows if x.get("self_error") is not None]
if own:
    print(f"\nthe model on each run's own costs (its own trace replayed as its own policy): "
          f"median |error| {100*statistics.median(e for _, e in own):.1f} %, within 10 %: "
          f"{sum(e <= 0.10 for _, e in own)} of {len(own)} runs")
    steady = [abs(x["predicted"] - x["measured"]) / x["measured"] for x in rows
              if x.get("render_drift") is not None and abs(x["render_drift"] - 1) <= 0.05]
    if steady:
        print(f"the A1 predictions of the runs whose renders ran within 5 % of the A1 run's "
              f"speed: median |error| {100*statistics.median(steady):.1f} %, within 10 %: "
              f"{sum(e <= 0.10 for e in steady)} of {len(steady)} runs")
    print("\n| policy | model on its own costs: median \\|error\\| | A1 prediction, renders within 5 % "
          "of the A1 run's speed: median \\|error\\| (runs) | A1 prediction, renders drifted more: "
          "median \\|error\\| (runs) | render drift, median (range) |")
    print("|---|---|---|---|---|")
    for policy in dict.fromkeys(x["policy"] for x in rows):
        mine = [x for x in rows if x["policy"] == policy]
        selfs = [abs(x["self_error"]) for x in mine if x.get("self_error") is not None]
        drifts = [x["render_drift"] for x in mine if x.get("render_drift") is not None]
        steady = [abs(x["predicted"] - x["measured"]) / x["measured"] for x in mine
                  if x.get("render_drift") is not None and abs(x["render_drift"] - 1) <= 0.05]
        moved = [abs(x["predicted"] - x["measured"]) / x["measured"] for x in mine
                 if x.get("render_drift") is not None and abs(x["render_drift"] - 1) > 0.05]
        if not selfs or not drifts:
            print(f"| {policy} | - | - | - | - |")
            continue
        cell = lambda v: f"{100*statistics.median(v):.1f} % ({len(v)})" if v else "- (0)"
        print(f"| {policy} | {100*statistics.median(selfs):.1f} % | {cell(steady)} | "
              f"{cell(moved)} | {statistics.median(drifts):.2f} ({min(drifts):.2f}-"
              f"{max(drifts):.2f}) |")
# The policy adaptive picks on the A1 trace, by that policy's measured median, against the
# best measured one.
print("\n| configuration | adaptive picked | its measured s | best measured | gap |")
print("|---|---|---|---|---|")
within = 0
configs = sorted({c for c, _ in cells})
for config in configs:
    med = {p: statistics.median(x["measured"] for x in rs)
           for (c, p), rs in cells.items() if c == config and p != "adaptive"}
    picks = [x["picked"] for x in cells[(config, "adaptive")] if x["picked"]]
    picked = max(sorted(set(picks)), key=picks.count) if picks else ""  # ties: by name
    best = min(med, key=med.get)
    gap = (med[picked] - med[best]) / med[best] if picked in med else float("nan")
    within += gap <= 0.05
    print(f"| {config} | {picked} | {med.get(picked, float('nan')):.3f} | {best} "
          f"{med[best]:.3f} | {100*gap:+.1f} % |")
print(f"\nadaptive's pick within 5 % of the best measured: {within} of {len(configs)}")
# The same, round by round: the pick from each round's A1 trace against the policies
# measured in that round.
rounds_within = rounds_all = 0
for config in configs:
    for r in sorted({x["round"] for x in rows if x["config"] == config}):
        m = {x["policy"]: x for x in rows if x["config"] == config and x["round"] == r}
        best = min(x["measured"] for p, x in m.items() if p != "adaptive")
        pick = m.get("adaptive", {}).get("picked", "")
        if pick in m:
            rounds_all += 1
            rounds_within += m[pick]["measured"] <= 1.05 * best
print(f"round by round: within 5 % of the round's best measured in {rounds_within} of "
      f"{rounds_all} rounds")
EOF
