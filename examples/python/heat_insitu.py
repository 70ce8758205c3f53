"""heat_insitu.py: a small MPI simulation in numpy that renders itself while it runs.

The Python twin of examples/heat_insitu/heat_insitu.cpp. Heat diffuses
through a box split into one block per rank (explicit finite differences,
one ghost layer exchanged with the six face neighbours every step). Every
`every` steps each rank extracts the isosurface u = 0.25 of its own block
and hands the triangles to a cinesched.Session, which renders the Cinema
views, composites them across ranks and adds them to one database with a
time column.

The isosurface is the library's own marching cubes (cinesched.marching_cubes),
run on the block's numpy grid in place: the same surface as the C++ example,
and neighbouring ranks' pieces meet without cracks.

    mpiexec -n 2 /usr/bin/python3 examples/python/heat_insitu.py OUT.cdb [steps] [every] [views] [size]

(PYTHONPATH must name the directory holding the built module, e.g. build/python.)
"""
import sys

import numpy as np
from mpi4py import MPI  # initialises MPI with MPI_THREAD_MULTIPLE, which the Session needs

import cinesched

BOX = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
CELLS = 40  # per axis of the whole box, whatever the rank count
ISO = 0.25


class HeatBlock:
    """One rank's block of the temperature field, indexed [x, y, z]: its grid
    points cell_lo..cell_hi inclusive (the marching cubes of cells [lo, hi)
    read the points on the far faces too), with a ghost layer on each side."""

    def __init__(self, blocks, rank):
        self.blocks, self.rank = blocks, rank
        lo, hi = np.array(blocks.cell_lo(rank)), np.array(blocks.cell_hi(rank))
        self.n = hi - lo + 1
        index = [np.arange(lo[a], hi[a] + 1) for a in range(3)]  # global point indices
        coords = [BOX[0][a] + (BOX[1][a] - BOX[0][a]) * index[a] / CELLS for a in range(3)]
        x, y, z = np.meshgrid(*coords, indexing="ij")

        def blob(cx, cy, cz):
            return np.exp(-((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) / 0.08)

        # Two hot spots; the box's faces are held at zero.
        self.u = np.zeros(tuple(self.n + 2), dtype=np.float32)
        self.u[1:-1, 1:-1, 1:-1] = blob(-0.35, -0.2, 0.1) + blob(0.4, 0.3, -0.2)
        self.on_box_face = np.zeros(tuple(self.n), dtype=bool)
        for a in range(3):
            shape = [1, 1, 1]
            shape[a] = -1
            self.on_box_face |= ((index[a] == 0) | (index[a] == CELLS)).reshape(shape)

    def interior(self):
        return self.u[1:-1, 1:-1, 1:-1]

    def step(self, comm):
        """One explicit step of u_t = laplace(u), dt at half the stability limit."""
        self.exchange_ghosts(comm)
        u, c = self.u, self.interior()
        lap = (u[:-2, 1:-1, 1:-1] + u[2:, 1:-1, 1:-1] + u[1:-1, :-2, 1:-1] + u[1:-1, 2:, 1:-1]
               + u[1:-1, 1:-1, :-2] + u[1:-1, 1:-1, 2:] - 6.0 * c)
        new = c + lap / 12.0
        new[self.on_box_face] = 0.0
        c[...] = new

    def exchange_ghosts(self, comm):
        """Neighbouring blocks share their boundary plane of grid points: each
        sends the plane just inside it and receives the neighbour's into its
        ghost layer. Axis by axis, whole planes, so edges travel too."""
        grid, me = self.blocks.grid, self.blocks.block_coords(self.rank)

        def rank_of(b):
            if any(b[a] < 0 or b[a] >= grid[a] for a in range(3)):
                return MPI.PROC_NULL
            return b[0] + grid[0] * (b[1] + grid[1] * b[2])  # block_coords' order, x fastest

        for a in range(3):
            n = self.n[a]
            # To the lower neighbour goes point plane 1 (plane 0 it shares), and
            # the upper one's lands in ghost n; then the other way round. In
            # self.u the planes are one further on (ghost -1 is index 0).
            for side, (out, into) in enumerate(((2, n + 1), (n - 1, 0))):
                to, source = list(me), list(me)
                to[a] += -1 if side == 0 else 1
                source[a] += 1 if side == 0 else -1
                send = np.ascontiguousarray(np.take(self.u, out, axis=a))
                recv = np.empty_like(send)
                source_rank = rank_of(source)
                comm.Sendrecv(send, dest=rank_of(to), sendtag=2 * a + side, recvbuf=recv,
                              source=source_rank, recvtag=2 * a + side)
                if source_rank != MPI.PROC_NULL:
                    plane = [slice(None)] * 3
                    plane[a] = into
                    self.u[tuple(plane)] = recv

    def isosurface(self, iso):
        # The interior is a strided view: marching_cubes reads it in place.
        return cinesched.marching_cubes(self.blocks, self.rank, self.interior(), iso)


def main(argv):
    comm = MPI.COMM_WORLD.Dup()  # the simulation's own communicator
    rank = comm.Get_rank()
    if len(argv) < 2:
        if rank == 0:
            print("usage: heat_insitu.py OUT.cdb [steps] [every] [views] [size]", file=sys.stderr)
        return 2
    steps, every, views, size_px = ([int(a) for a in argv[2:6]] + [40, 10, 8, 256][len(argv[2:6]):])

    blocks = cinesched.Decomposition(comm.Get_size(), CELLS, BOX)
    heat = HeatBlock(blocks, rank)
    cameras = cinesched.make_views("cinema", views, BOX, size_px, size_px)
    try:
        with cinesched.Session(comm, policy="no-gather") as session:
            session.add_cinema_sink(argv[1])
            for n in range(steps + 1):
                if n % every == 0:
                    positions, indices, _ = heat.isosurface(ISO)
                    # Colour by height; a contiguous copy, as render() reads arrays in place.
                    heights = positions[:, 2].copy()
                    r = session.render(n / 12.0, n, positions, indices, scalars=heights,
                                       bounds=BOX, views=cameras, width=size_px, height=size_px,
                                       colouring=(-1.0, 1.0))
                    if rank == 0:
                        print(f"step {n}: {r['images']} images in {r['seconds']:.3f} s "
                              f"(render {r['render_seconds']:.3f} s, BVH {r['bvh_seconds']:.3f} s)",
                              flush=True)
                heat.step(comm)
    except cinesched.Error as e:
        # The same Error on every rank: the simulation decides; here it stops.
        if rank == 0:
            print(f"heat_insitu: rendering failed: {e}", file=sys.stderr)
        return 1
    finally:
        comm.Free()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
