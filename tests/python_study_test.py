"""cinesched.replay() and cinesched.study() from Python, under mpiexec -n 2:

    mpiexec -n 2 /usr/bin/python3 tests/python_study_test.py CINESCHED TRACE SYNTH SCRATCH

replay() must give the numbers `cinesched replay --json` prints for the same input and
options, with its assumptions and check; study() must run a small matrix collectively,
return its rows on rank 0 as results.json holds them, and refuse a bad config on every
rank alike. The exit code is 1 if any check failed on any rank.
"""
import json
import os
import shutil
import subprocess
import sys
import traceback

from mpi4py import MPI

import cinesched

comm = MPI.COMM_WORLD
rank = comm.Get_rank()
exe, trace, synth, scratch = sys.argv[1:5]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print(f"rank {rank}: FAIL: {what}", file=sys.stderr, flush=True)


def cli_json(*args):
    out = subprocess.run([exe, "replay", *args, "--json"], check=True, capture_output=True,
                         text=True, env={k: v for k, v in os.environ.items()
                                         if not k.startswith(("OMPI_", "PMIX_"))})
    return json.loads(out.stdout)


try:
    # replay: the CLI's figures, for a trace (with its check) and a synth-trace file.
    if rank == 0:
        for args, kwargs in [((trace,), {}),
                             ((trace, "--policy", "no-gather", "--budget", "48KiB",
                               "--compositor", "radix-k"),
                              {"policy": "no-gather", "budget": "48KiB",
                               "compositor": "radix-k"}),
                             ((synth, "--ranks", "27"), {"ranks": 27})]:
            r = cinesched.replay(args[0], **kwargs)
            cli = cli_json(*args)
            check([p["policy"] for p in r["predictions"]] == [p["policy"] for p in cli],
                  f"replay{args}: the CLI's policies")
            check([p["total_seconds"] for p in r["predictions"]]
                  == [p["total_seconds"] for p in cli], f"replay{args}: the CLI's totals")
            check(r["assumptions"] == cli[0]["assumptions"], f"replay{args}: the assumptions")
            if "compositor" in kwargs:
                check(r["assumptions"]["compositor"]["algorithm"] == "radix-k",
                      "replay: compositor=radix-k is assumed")
        r = cinesched.replay(trace)
        check(r["check"] is not None and r["check"]["policy"] == "traditional",
              "replay of a trace checks the recorded policy")
        check(cinesched.replay(synth, ranks=8)["check"] is None,
              "a synth-trace file has no recorded run to check")
        for bad, word in [({"policy": "nope"}, "--policy"), ({"compositor": "tree"}, "--compositor"),
                          ({"budget": -1}, "budget")]:
            try:
                cinesched.replay(trace, **bad)
                check(False, f"replay({bad}) accepted")
            except ValueError as e:
                check(word in str(e), f"replay({bad}): '{e}' names {word}")
                check(isinstance(e, cinesched.Error) and e.kind == "bad_input" and e.rank == 0,
                      f"replay({bad}): {type(e).__name__}")
        # Every failure is the one cinesched.Error with kind, rank, task and message:
        # a file that is no run, rank counts it holds no costs for.
        not_a_run = os.path.join(scratch, "not-a-run.json")
        os.makedirs(scratch, exist_ok=True)
        with open(not_a_run, "w") as f:
            f.write("{\"traceEvents\": 3")
        for args, kwargs, words in [((not_a_run,), {}, "not-a-run.json"),
                                    ((synth,), {"ranks": 16}, "no costs for 16 ranks")]:
            try:
                cinesched.replay(*args, **kwargs)
                check(False, f"replay({args}, {kwargs}) accepted")
            except cinesched.Error as e:
                check(isinstance(e, cinesched.ArgumentError) and e.kind == "bad_input"
                      and e.rank == 0 and e.task == "replay" and words in e.message,
                      f"replay({args}, {kwargs}): {type(e).__name__} {e.kind!r} {e.rank} "
                      f"{e.task!r} {e.message!r}")

    # study: measured at 2 ranks, simulated at 8, rows back on rank 0.
    out = os.path.join(scratch, "study")
    if rank == 0:
        shutil.rmtree(scratch, ignore_errors=True)
        os.makedirs(scratch)
    comm.Barrier()
    config = {"name": "py", "cells": 16, "images": [4], "resolutions": ["32x32"],
              "policies": ["traditional", "no-gather"],
              "phases": [{"name": "here", "ranks": [0]}, {"name": "far", "ranks": [8]}]}
    s = cinesched.study(comm, config, out)
    if rank == 0:
        held = json.load(open(os.path.join(out, "results.json")))
        check(s["rows"] == held, "study: the rows are results.json's")
        check(sorted((r["mode"], r["ranks"]) for r in s["rows"])
              == [("measured", 2), ("measured", 2), ("simulated", 8), ("simulated", 8)],
              f"study: 2 measured and 2 simulated cells: {s['rows']}")
        check("Figure 1" in s["summary"] and os.path.exists(os.path.join(out, "tables", "summary.md")),
              "study: the tables are written and returned")
    else:
        check(s["rows"] == [] and s["summary"] == "", "study: rows on rank 0 only")
    # The same out again without resume: refused on every rank alike.
    try:
        cinesched.study(comm, config, out)
        check(False, "study over a finished study without resume accepted")
    except ValueError as e:
        check("--resume" in str(e), f"study: '{e}' says --resume")
        check(isinstance(e, cinesched.Error) and e.kind == "bad_input" and e.rank == 0
              and e.task == "claiming the output directory", f"study over a study: {e.task!r}")
    # A plan too large to build: refused before anything is written, as the CLI refuses it.
    try:
        cinesched.study(comm, {"name": "big", "cells": 64, "images": [100000],
                               "resolutions": ["32x32"], "policies": ["traditional"],
                               "phases": [{"name": "far", "ranks": [65536]}]}, out + "-big")
        check(False, "a study of 6553600000 render tasks per plan accepted")
    except cinesched.Error as e:
        check(isinstance(e, cinesched.ArgumentError) and e.kind == "bad_input" and e.rank == 0
              and "more than the 16777216 a plan may hold" in e.message
              and not os.path.exists(out + "-big"), f"a plan too large: {e}")
    try:
        cinesched.study(comm, {"phases": [{"camera": "x"}]}, out + "2")
        check(False, "a config with an unknown key accepted")
    except ValueError as e:
        check("phases[0].camera: unknown key" in str(e), f"study: '{e}' names the key")
        check(isinstance(e, cinesched.Error) and e.kind == "bad_input" and e.rank == 0,
              f"a bad config: {type(e).__name__}")
except Exception:
    traceback.print_exc()
    comm.Abort(1)

all_failures = comm.allreduce(len(failures))
if rank == 0:
    print("python study: " + ("ok" if all_failures == 0 else f"{all_failures} failures"))
sys.exit(1 if all_failures else 0)
