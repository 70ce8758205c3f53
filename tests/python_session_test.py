"""The Python module under mpiexec: a Session on an mpi4py communicator, the
host's numpy triangles over time steps, a Cinema sink and callbacks, errors
that reach every rank alike.

    mpiexec -n 2 /usr/bin/python3 tests/python_session_test.py SCRATCH_DIR [LEVEL]

with PYTHONPATH naming the directory of the built module; LEVEL is the MPI
thread level mpi4py initialises MPI with (mpi4py.rc.thread_level:
'multiple', its default, 'serialized', 'funneled' or 'single'). Every rank runs
every check; the exit code is 1 if any check failed on any rank. An
unexpected exception aborts the job rather than leave peers waiting.
"""
import csv
import os
import shutil
import sys
import threading
import traceback

import mpi4py
import numpy as np

if len(sys.argv) > 2:
    mpi4py.rc.thread_level = sys.argv[2]
from mpi4py import MPI  # noqa: E402  (after the thread level is chosen)

import cinesched

comm = MPI.COMM_WORLD
rank, size = comm.Get_rank(), comm.Get_size()
failures = []

VIEWS, W, H = 4, 64, 48
BOX = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))


def check(condition, what):
    if not condition:
        failures.append(what)
        print(f"rank {rank}: FAILED: {what}", file=sys.stderr, flush=True)


def my_square():
    """This rank's slice of one square in z = 0; scalar = x."""
    x0 = -1.0 + 2.0 * rank / size
    x1 = x0 + 2.0 / size
    positions = np.array([[x0, -0.5, 0], [x1, -0.5, 0], [x1, 0.5, 0], [x0, 0.5, 0]],
                         dtype=np.float32)
    indices = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
    return positions, indices, positions[:, 0].copy()


def scratch(out, name):
    path = os.path.join(out, name)
    if rank == 0:
        shutil.rmtree(path, ignore_errors=True)
    comm.Barrier()
    return path


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def test_time_steps_sink_and_failing_callback(out):
    db = scratch(out, "steps.cdb")
    events, lock = [], threading.Lock()

    def collect(image):  # on worker threads, maybe several at once
        with lock:
            events.append(image)

    class HostFailure(Exception):
        pass

    victim = size - 1  # owns view victim under no-gather (view i on rank i mod P)

    def fail_in_cycle_3(image):
        if image["cycle"] == 3 and rank == victim:
            raise HostFailure("the host's callback failed")

    outcomes = []  # (step, succeeded), from the thread that calls render()

    positions, indices, scalars = my_square()
    with cinesched.Session(comm, policy="no-gather") as session:
        session.add_cinema_sink(db)
        session.add_callback(collect, on_outcome=lambda step, ok: outcomes.append((step, ok)))
        session.add_callback(fail_in_cycle_3)

        def step(time, cycle, changed):
            return session.render(time, cycle, positions, indices, scalars=scalars, bounds=BOX,
                                  camera="cinema", count=VIEWS, width=W, height=H,
                                  colouring=(-1.0, 1.0), geometry_changed=changed)

        for n in range(3):
            report = step(0.1 * n, n, n == 0)
            check(report["images"] == VIEWS, f"step {n}: report says {report['images']} images")
            check(report["plan_reused"] == (n > 0), f"step {n}: plan_reused {report['plan_reused']}")
            check(report["index"] == n, f"step {n}: index {report['index']}")
            if n > 0:
                check(report["bvh_seconds"] == 0, f"step {n}: BVH rebuilt for unchanged geometry")

        delivered = comm.allreduce(len(events), op=MPI.SUM)
        check(delivered == 3 * VIEWS, f"{delivered} images delivered over all ranks, not {3 * VIEWS}")
        got = {(e["cycle"], e["view"]) for e in events}
        want = {(n, v) for n in range(3) for v in range(VIEWS) if v % size == rank}
        check(got == want, f"rank {rank} got images {sorted(got)}, not {sorted(want)}")
        views = cinesched.make_views("cinema", VIEWS, BOX, W, H)
        foreground = 0
        for e in events:
            depth, rgba = e["depth"], e["rgba"]
            check(depth.shape == (H, W) and depth.dtype == np.float32, f"depth {depth.shape} {depth.dtype}")
            check(rgba.shape == (H, W, 4) and rgba.dtype == np.uint8, f"rgba {rgba.shape} {rgba.dtype}")
            check(abs(e["time"] - 0.1 * e["cycle"]) < 1e-12, f"time {e['time']} for cycle {e['cycle']}")
            check(e["type"] == "static", f"type {e['type']}")
            check((e["phi"], e["theta"]) == (views[e["view"]].phi, views[e["view"]].theta),
                  f"view {e['view']}: phi, theta {e['phi']}, {e['theta']}")
            hit = np.isfinite(depth)
            foreground += int(hit.sum())
            check(np.all(rgba[hit][:, 3] == 255), "a foreground pixel is not opaque")
            check(np.all(rgba[~hit] == 0), "a background pixel has colour")
        foreground = comm.allreduce(foreground, op=MPI.SUM)
        check(foreground > 0, "no image shows the squares")

        if rank == 0:
            header, rows = read_csv(os.path.join(db, "data.csv"))
            check(header[:5] == ["time", "cycle", "view", "phi", "theta"] and header[-1] == "FILE",
                  f"data.csv header {header}")
            check(len(rows) == 3 * VIEWS, f"data.csv has {len(rows)} rows, not {3 * VIEWS}")
            times = sorted({round(float(r[0]), 6) for r in rows})
            check(times == [0.0, 0.1, 0.2], f"data.csv times {times}")
            for r in rows:
                check(os.path.isfile(os.path.join(db, r[-1])), f"data.csv names missing {r[-1]}")

        # A callback that raises on one rank: the same Error on every rank.
        try:
            step(0.3, 3, False)
            check(False, "the step succeeded although a callback raised")
        except cinesched.Error as e:
            check(e.rank == victim, f"Error.rank {e.rank}, not {victim}")
            check(e.kind == "failed" and not isinstance(e, ValueError), f"Error.kind {e.kind!r}")
            check(e.message == "HostFailure: the host's callback failed", f"Error.message {e.message!r}")
            check(e.task != "", "Error.task is empty")
            check(str(e).startswith(f"rank {victim}"), f"str(Error) {str(e)!r}")
            if rank == victim:
                check(isinstance(e.__cause__, HostFailure), f"__cause__ {e.__cause__!r}")
            else:
                check(e.__cause__ is None, f"__cause__ {e.__cause__!r} on a rank that did not fail")

        # Every rank heard which steps succeeded, the failed one included.
        check(outcomes == [(0, True), (1, True), (2, True), (3, False)], f"outcomes {outcomes}")

        # ... and the next step works.
        report = step(0.4, 4, False)
        check(outcomes[-1] == (4, True), f"outcome of the step after the failure {outcomes[-1]}")
        check(report["threads"] >= 1 and report["ranks_on_node"] == size,
              f"threads {report['threads']}, ranks_on_node {report['ranks_on_node']}")
        check(report["images"] == VIEWS, f"after the failure: {report['images']} images")
        good = comm.allreduce(sum(1 for e in events if e["cycle"] != 3), op=MPI.SUM)
        check(good == 4 * VIEWS, f"{good} images of the good steps delivered, not {4 * VIEWS}")
        if rank == 0:
            _, rows = read_csv(os.path.join(db, "data.csv"))
            times = sorted({round(float(r[0]), 6) for r in rows})
            check(len(rows) == 4 * VIEWS and times == [0.0, 0.1, 0.2, 0.4],
                  f"after the failed step data.csv has {len(rows)} rows, times {times}")


def test_restart_continues_the_database(out):
    """5 cycles, then a run restarted at cycle 3 for 4 cycles: data.csv holds
    cycles 1-2 of the first run and 3-6 of the second, every row's file
    exists and every image file has its row."""
    db = scratch(out, "restart.cdb")
    positions, indices, scalars = my_square()

    def run(cycles, **sink):
        with cinesched.Session(comm, policy="no-gather", threads=1) as session:
            session.add_cinema_sink(db, **sink)
            for c in cycles:
                session.render(0.1 * c, c, positions, indices, scalars=scalars, bounds=BOX,
                               camera="cinema", count=VIEWS, width=16, height=16,
                               geometry_changed=c == cycles[0])

    run(range(1, 6))
    run(range(3, 7), restart_cycle=3)
    if rank == 0:
        _, rows = read_csv(os.path.join(db, "data.csv"))
        cycles = [int(r[1]) for r in rows]
        check(cycles == [c for c in range(1, 7) for _ in range(VIEWS)], f"cycles {cycles}")
        named = {r[-1] for r in rows}
        files = {os.path.relpath(os.path.join(d, f), db)
                 for d, _, fs in os.walk(os.path.join(db, "images")) for f in fs}
        check(named == files, f"files without rows {files - named}, rows without files {named - files}")
        check([float(r[0]) for r in rows] == [0.1 * c for c in cycles], "times not exact")
    try:
        run([2], restart_cycle="3")
        check(False, "restart_cycle='3' was accepted")
    except ValueError as e:
        check("restart_cycle must be an integer" in str(e), f"message {e!r}")


def test_bad_argument_on_one_rank():
    positions, indices, _ = my_square()
    with cinesched.Session(comm, policy="traditional", threads=1) as session:
        mine = positions.astype(np.float64) if rank == size - 1 else positions
        try:
            session.render(0.0, 0, mine, indices, count=2, width=16, height=16)
            check(False, "float64 positions on one rank were accepted")
        except cinesched.ArgumentError as e:
            check(isinstance(e, ValueError) and isinstance(e, cinesched.Error), "not both kinds")
            check(e.kind == "bad_input", f"ArgumentError.kind {e.kind!r}")
            check(e.rank == size - 1, f"ArgumentError.rank {e.rank}")
            check("positions" in e.message and "float64" in e.message, f"message {e.message!r}")
        try:
            session.render(0.0, 0, positions, indices[:, ::-1], count=2, width=16, height=16)
            check(False, "non-contiguous indices were accepted")
        except cinesched.ArgumentError as e:
            check("indices" in e.message and "non-contiguous" in e.message, f"message {e.message!r}")
        try:
            session.render(0.0, 0, positions, indices, count=2, type="hdr")
            check(False, "type 'hdr' was accepted")
        except cinesched.ArgumentError as e:
            check("'static' or 'explorable'" in e.message, f"message {e.message!r}")
        # Images beyond a rank's memory (64 of 16384^2 held at once): refused
        # up front on every rank, before anything is allocated for them.
        with cinesched.Session(comm, policy="render-then-composite", threads=1) as big:
            try:
                big.render(0.0, 0, positions, indices, count=64, width=16384, height=16384)
                check(False, "64 images of 16384x16384 were accepted")
            except cinesched.Error as e:
                check("16384x16384 static images: the plan holds" in e.message
                      and e.task == "checking the step's memory", f"Error {e}")
                check(e.kind == "bad_input" and isinstance(e, cinesched.ArgumentError),
                      f"images beyond memory: {type(e).__name__} of kind {e.kind!r}")
        report = session.render(0.0, 0, positions, indices, count=2, width=16, height=16)
        check(report["images"] == 2, "the session is unusable after bad arguments")
    try:
        cinesched.Session(None)
        check(False, "Session(None) was accepted")
    except TypeError:
        pass
    # A bad option on one rank is the same ArgumentError on every rank, not
    # a rank raising alone while the others wait in the Session's collectives.
    try:
        cinesched.Session(comm, policy="nope" if rank == size - 1 else "no-gather")
        check(False, "an unknown policy on one rank was accepted")
    except cinesched.ArgumentError as e:
        check(e.rank == size - 1 and "no-gather" in e.message, f"ArgumentError {e}")


def test_explorable_image_of_a_host_camera():
    """A camera 3 units in front of the squares: depth 3 at the centre, the
    scalar (x) across the image, normals along z."""
    positions, indices, scalars = my_square()
    images = []
    head_on = cinesched.View(position=(0, 0, 3), direction=(0, 0, -2), up=(0, 1, 0.5),
                             fov_y_degrees=45, phi=0, theta=0)
    check(head_on.direction == (0.0, 0.0, -1.0) and head_on.up == (0.0, 1.0, 0.0),
          f"View not normalised: {head_on.direction}, {head_on.up}")
    with cinesched.Session(comm, policy="no-gather", threads=1) as session:
        session.add_callback(images.append)
        session.render(1.0, 10, positions, indices, scalars=scalars, views=[head_on],
                       width=64, height=64, type="explorable")
    check(comm.allreduce(len(images), op=MPI.SUM) == 1, "not one image over all ranks")
    for e in images:
        depth, scalar, normal = e["depth"], e["scalar"], e["normal"]
        check(e["type"] == "explorable" and "rgba" not in e, "explorable image has rgba")
        check(scalar.shape == (64, 64) and normal.shape == (64, 64, 3), "explorable shapes")
        check(abs(depth[32, 32] - 3.0) < 0.01, f"depth at the centre {depth[32, 32]}")
        hit = np.isfinite(depth)
        check(np.all(np.abs(normal[hit][:, 2]) > 0.999), "a normal of the squares is not along z")
        check(np.all(normal[~hit] == 0) and np.all(scalar[~hit] == 0), "background has payload")
        # 45 degrees at distance 3: columns 16 and 48 see x = -/+ 0.6.
        left, right = sorted([scalar[32, 16], scalar[32, 48]])
        check(abs(left + 0.6) < 0.06 and abs(right - 0.6) < 0.06, f"scalars {left}, {right}")


def test_marching_cubes_of_a_grid():
    """The isosurface of distance-from-centre on each rank's block is the sphere."""
    d = cinesched.Decomposition(size, 16, BOX)
    lo, hi = np.array(d.cell_lo(rank)), np.array(d.cell_hi(rank))
    axes = [np.linspace(-1 + 2 * lo[a] / 16, -1 + 2 * hi[a] / 16, hi[a] - lo[a] + 1) for a in range(3)]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    values = np.sqrt(x * x + y * y + z * z).astype(np.float32)
    positions, indices, scalars = cinesched.marching_cubes(d, rank, values, 0.6)
    check(positions.dtype == np.float32 and positions.shape[1] == 3, "positions dtype or shape")
    check(indices.dtype == np.uint32 and indices.shape[1] == 3, "indices dtype or shape")
    check(scalars.shape == (positions.shape[0],), "one scalar per vertex")
    radius = np.linalg.norm(positions, axis=1)
    check(np.all(np.abs(radius - 0.6) < 0.03), f"vertices off the sphere: {radius.min()}..{radius.max()}")
    check(indices.size == 0 or indices.max() < positions.shape[0], "an index out of range")
    triangles = comm.allreduce(indices.shape[0], op=MPI.SUM)
    check(triangles > 100, f"{triangles} triangles of the sphere")
    try:
        cinesched.marching_cubes(d, rank, values[:-1], 0.6)
        check(False, "a grid of the wrong shape was accepted")
    except ValueError:
        pass


def test_budget_compositor_time_budget_and_close():
    """budget_bytes batches within the budget, every compositor gives the
    same images, time_budget_seconds renders a prefix of the views, and a
    closed Session refuses further use."""
    positions, indices, scalars = my_square()
    views = 8
    step = dict(scalars=scalars, bounds=BOX, camera="cinema", count=views, width=W, height=H,
                colouring=(-1.0, 1.0))
    image = W * H * 8  # a static image: float depth and RGBA8

    def run(**options):
        got = {}
        with cinesched.Session(comm, policy="no-gather", threads=1, **options) as session:
            session.add_callback(lambda e: got.__setitem__(e["view"], (e["depth"], e["rgba"])))
            report = session.render(0.0, 0, positions, indices, **step)
        return got, report

    def same(a, b):
        return a.keys() == b.keys() and all(
            np.array_equal(a[v][0], b[v][0]) and np.array_equal(a[v][1], b[v][1]) for v in a)

    ref, report = run()
    check(report["batch_size"] == views, f"unlimited: batch of {report['batch_size']}")
    check(comm.allreduce(len(ref), op=MPI.SUM) == views, "not every view delivered")
    # One node, no budget: in place through the node-shared arena.
    check(report["composite_transport_used"] == "shared" and report["composites_in_place"] > 0
          and report["composites_as_messages"] == 0,
          f"unlimited: composites {report['composite_transport_used']} "
          f"({report['composites_in_place']} in place, {report['composites_as_messages']} as messages)")
    budget = 8 * image  # one image in flight needs five: itself and the compositor's scratch
    got, report = run(budget_bytes=budget)
    check(report["composite_transport_used"] == "messages" and report["composites_in_place"] == 0,
          f"budget: composites {report['composite_transport_used']}, not as messages")
    check(report["batch_size"] < views, f"budget of 8 images: batch of {report['batch_size']}")
    check(0 < report["peak_reserved_bytes"] <= budget,
          f"budget {budget}: peak reserved {report['peak_reserved_bytes']}")
    check(same(got, ref), "the budgeted run's images differ")
    for compositor in ("binary-swap", "radix-k"):
        got, _ = run(compositor=compositor)
        check(same(got, ref), f"{compositor}'s images differ from direct-send's")
    for bad, words in ((dict(compositor="tree"), "radix-k"), (dict(budget_bytes="lots"), "budget_bytes")):
        try:
            run(**bad)
            check(False, f"{bad} was accepted")
        except cinesched.ArgumentError as e:
            check(words in e.message, f"{bad}: message {e.message!r}")
    try:  # below one image: the plan is refused, with both numbers, on every rank
        run(budget_bytes=image // 2)
        check(False, "a budget of half an image was accepted")
    except cinesched.Error as e:
        check(str(image // 2) in e.message and str(image) in e.message, f"message {e.message!r}")
        check(e.kind == "bad_input" and e.rank == 0, f"a budget too small: {e.kind!r}, rank {e.rank}")

    with cinesched.Session(comm, policy="no-gather", threads=1) as session:
        report = session.render(0.0, 0, positions, indices, time_budget_seconds=1e6, **step)
        check(report["images"] == views and report["views_requested"] == views,
              f"a budget of 1e6 s: {report['images']} of {report['views_requested']} views")
        check(report["predicted_seconds"] > 0, "no prediction under a time budget")
        report = session.render(0.1, 1, None, None, time_budget_seconds=1e-9,
                                geometry_changed=False, **step)
        check(report["images"] == 1, f"a budget nothing fits: {report['images']} images, not 1")
        try:
            session.render(0.2, 2, None, None, time_budget_seconds="soon", geometry_changed=False,
                           **step)
            check(False, "time_budget_seconds='soon' was accepted")
        except cinesched.ArgumentError as e:
            check("time_budget_seconds" in e.message, f"message {e.message!r}")

    session = cinesched.Session(comm, policy="no-gather", threads=1)
    session.close()
    session.close()  # a second close is harmless
    for use in (lambda: session.render(0.0, 0, positions, indices, **step),
                lambda: session.threads, lambda: session.add_cinema_sink("/nonexistent/closed.cdb")):
        try:
            use()
            check(False, "a closed Session was used")
        except RuntimeError as e:
            check("closed" in str(e), f"closed Session: {e!r}")
    # The communicator is free for a new Session.
    _, report = run()
    check(report["images"] == views, "no Session works after a close()")


def main():
    out = sys.argv[1]
    if rank == 0:
        os.makedirs(out, exist_ok=True)
    comm.Barrier()
    tests = [lambda: test_time_steps_sink_and_failing_callback(out),
             lambda: test_restart_continues_the_database(out), test_bad_argument_on_one_rank,
             test_explorable_image_of_a_host_camera, test_marching_cubes_of_a_grid,
             test_budget_compositor_time_budget_and_close]
    for test in tests:
        test()
    failed = comm.allreduce(len(failures), op=MPI.SUM)
    if rank == 0:
        print(f"python_session_test on {size} ranks: {failed} failed checks")
    return 1 if failed else 0


if __name__ == "__main__":
    try:
        code = main()
    except BaseException:  # a peer would wait for this rank forever
        traceback.print_exc()
        sys.stderr.flush()
        comm.Abort(1)
    sys.exit(code)
