// heat_insitu: a small MPI simulation that renders itself while it runs.
//
// Heat diffuses through a box split into one block per rank (explicit finite
// differences, one ghost layer exchanged with the six face neighbours each
// step). Every `every` steps each rank extracts the isosurface u = iso from
// its own block and hands the triangles to a cinesched::Session, which
// renders the Cinema views, composites them across ranks and adds them to
// one database with a time column.
//
//   mpiexec -n 2 heat_insitu OUT.cdb [steps] [every] [views] [size]
#include <mpi.h>

#include <cinesched/cinesched.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

// One rank's block of the temperature field with a ghost layer on each side.
class HeatBlock {
 public:
  HeatBlock(const cinesched::Decomposition& d, int rank) : d_(d), rank_(rank) {
    lo_ = d.cell_lo(rank);
    const auto hi = d.cell_hi(rank);
    // Grid points [lo, hi] inclusive: the marching cubes of cells [lo, hi)
    // read the points on the far faces too.
    for (int a = 0; a < 3; ++a) n_[a] = hi[a] - lo_[a] + 1;
    u_.assign(std::size_t(n_[0] + 2) * (n_[1] + 2) * (n_[2] + 2), 0.0f);
    next_ = u_;
    // Two hot spots; the box's faces are held at zero.
    for (int k = 0; k < n_[2]; ++k)
      for (int j = 0; j < n_[1]; ++j)
        for (int i = 0; i < n_[0]; ++i) {
          const cinesched::Vec3 p = d.vertex(lo_[0] + i, lo_[1] + j, lo_[2] + k);
          auto blob = [&](float x, float y, float z) {
            const float r2 = (p.x - x) * (p.x - x) + (p.y - y) * (p.y - y) + (p.z - z) * (p.z - z);
            return std::exp(-r2 / 0.08f);
          };
          at(u_, i, j, k) = blob(-0.35f, -0.2f, 0.1f) + blob(0.4f, 0.3f, -0.2f);
        }
  }

  // One explicit step of u_t = laplace(u), dt at the stability limit's half.
  void step(MPI_Comm comm) {
    exchange_ghosts(comm);
    const int cells = d_.cells();
    for (int k = 0; k < n_[2]; ++k)
      for (int j = 0; j < n_[1]; ++j)
        for (int i = 0; i < n_[0]; ++i) {
          const int g[3] = {lo_[0] + i, lo_[1] + j, lo_[2] + k};
          if (g[0] == 0 || g[1] == 0 || g[2] == 0 || g[0] == cells || g[1] == cells ||
              g[2] == cells) {
            at(next_, i, j, k) = 0.0f;  // the box's faces
            continue;
          }
          const float lap = at(u_, i - 1, j, k) + at(u_, i + 1, j, k) + at(u_, i, j - 1, k) +
                            at(u_, i, j + 1, k) + at(u_, i, j, k - 1) + at(u_, i, j, k + 1) -
                            6.0f * at(u_, i, j, k);
          at(next_, i, j, k) = at(u_, i, j, k) + (1.0f / 12.0f) * lap;
        }
    std::swap(u_, next_);
  }

  // The temperature at a global grid point of this block.
  float sample(const cinesched::Vec3& p) const {
    const cinesched::Box& box = d_.domain();
    auto index = [&](float x, float lo, float hi, int a) {
      return int(std::lround((x - lo) / (hi - lo) * d_.cells())) - lo_[a];
    };
    return at(u_, index(p.x, box.lo.x, box.hi.x, 0), index(p.y, box.lo.y, box.hi.y, 1),
              index(p.z, box.lo.z, box.hi.z, 2));
  }

 private:
  float& at(std::vector<float>& f, int i, int j, int k) const {
    return f[(std::size_t(k + 1) * (n_[1] + 2) + (j + 1)) * (n_[0] + 2) + (i + 1)];
  }
  float at(const std::vector<float>& f, int i, int j, int k) const {
    return f[(std::size_t(k + 1) * (n_[1] + 2) + (j + 1)) * (n_[0] + 2) + (i + 1)];
  }

  // Neighbouring blocks share their boundary plane of grid points; each
  // sends the plane just inside it and receives the neighbour's into its
  // ghost layer.
  void exchange_ghosts(MPI_Comm comm) {
    const auto grid = d_.grid();
    const auto me = d_.block_coords(rank_);
    auto rank_of = [&](std::array<int, 3> b) {
      for (int a = 0; a < 3; ++a)
        if (b[a] < 0 || b[a] >= grid[a]) return MPI_PROC_NULL;
      return b[0] + grid[0] * (b[1] + grid[1] * b[2]);
    };
    for (int a = 0; a < 3; ++a) {
      const int u = (a + 1) % 3, v = (a + 2) % 3;
      std::vector<float> send(std::size_t(n_[u] + 2) * (n_[v] + 2)), recv(send.size());
      for (int side = 0; side < 2; ++side) {
        std::array<int, 3> to = me;
        to[a] += side == 0 ? -1 : 1;
        std::array<int, 3> from = me;
        from[a] -= side == 0 ? -1 : 1;
        // To the lower neighbour goes plane 1 (plane 0 it shares); to the
        // upper one plane n-2; what comes in lands in ghost n or -1.
        const int out = side == 0 ? 1 : n_[a] - 2, in = side == 0 ? n_[a] : -1;
        plane(u_, a, out, send, false);
        MPI_Sendrecv(send.data(), int(send.size()), MPI_FLOAT, rank_of(to), a * 2 + side,
                     recv.data(), int(recv.size()), MPI_FLOAT, rank_of(from), a * 2 + side, comm,
                     MPI_STATUS_IGNORE);
        if (rank_of(from) != MPI_PROC_NULL) plane(u_, a, in, recv, true);
      }
    }
  }

  void plane(std::vector<float>& f, int axis, int index, std::vector<float>& buf, bool write) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    std::size_t n = 0;
    for (int b = -1; b <= n_[v]; ++b)
      for (int c = -1; c <= n_[u]; ++c) {
        int ijk[3];
        ijk[axis] = index;
        ijk[u] = c;
        ijk[v] = b;
        float& x = at(f, ijk[0], ijk[1], ijk[2]);
        if (write)
          x = buf[n++];
        else
          buf[n++] = x;
      }
  }

  const cinesched::Decomposition& d_;
  int rank_;
  std::array<int, 3> lo_{}, n_{};
  std::vector<float> u_, next_;
};

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  int code = 0;
  {
    MPI_Comm comm;  // the simulation's own communicator
    MPI_Comm_dup(MPI_COMM_WORLD, &comm);
    int rank = 0, size = 1;
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &size);
    if (argc < 2) {
      if (rank == 0)
        std::fprintf(stderr, "usage: heat_insitu OUT.cdb [steps] [every] [views] [size]\n");
      MPI_Finalize();
      return 2;
    }
    const int steps = argc > 2 ? std::atoi(argv[2]) : 40;
    const int every = argc > 3 ? std::atoi(argv[3]) : 10;
    const int views = argc > 4 ? std::atoi(argv[4]) : 8;
    const int size_px = argc > 5 ? std::atoi(argv[5]) : 256;

    const cinesched::Box box{{-1, -1, -1}, {1, 1, 1}};
    const cinesched::Decomposition blocks(size, 40, box);
    HeatBlock heat(blocks, rank);
    try {
      cinesched::Session session(comm, {.policy = cinesched::find_policy("no-gather")});
      session.add_sink(std::make_shared<cinesched::CinemaSink>(argv[1]));
      const auto cameras =
          cinesched::make_views(cinesched::CameraSetKind::cinema, views, box, size_px, size_px);
      for (int n = 0; n <= steps; ++n) {
        if (n % every == 0) {
          cinesched::TriangleMesh surface = cinesched::marching_cubes(
              blocks, rank, [&](const cinesched::Vec3& p) { return heat.sample(p); }, 0.25f);
          // Colour by height: the scalar each vertex carries.
          for (std::size_t v = 0; v < surface.vertex_count(); ++v)
            surface.scalars[v] = surface.positions[3 * v + 2];
          cinesched::StepInput step;
          step.time = n / 12.0;  // as the Python example: data.csv keeps every digit
          step.cycle = n;
          step.mesh = surface.view();
          step.bounds = box;
          step.views = cameras;
          step.width = step.height = size_px;
          step.colouring = {.enabled = true, .lo = -1, .hi = 1};
          const cinesched::StepReport r = session.render(step);
          if (rank == 0)
            std::printf("step %d: %d images in %.3f s (render %.3f s, BVH %.3f s)\n", n, r.images,
                        r.seconds, r.render_seconds, r.bvh_seconds);
        }
        heat.step(comm);
      }
    } catch (const cinesched::Error& e) {
      // The same Error on every rank: the simulation decides; here it stops.
      if (rank == 0) std::fprintf(stderr, "heat_insitu: rendering failed: %s\n", e.what());
      code = 1;
    }
    MPI_Comm_free(&comm);
  }
  MPI_Finalize();
  return code;
}
