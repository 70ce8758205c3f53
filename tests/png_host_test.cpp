// A host that writes only PNG databases never loads OpenImageIO: the PNG
// encoder is the library's own (tasks/png_encoder.hpp), and the codec module
// with OpenImageIO, whose OpenVDB dependency starts log4cplus's pool of 4
// threads, is loaded only for OpenEXR files and reads. Checked in the
// process itself, under mpiexec, after a Session step that wrote PNG files
// on every rank: /proc/self/maps has none of those libraries, and the step
// left as many threads as the same step with its images in memory (oneTBB's
// workers, its own pool, which stays). Then, as a control that the maps are
// read right, one OpenEXR write maps OpenImageIO. A binary of its own: any
// earlier test in the same process could have loaded the module.
#include <gtest/gtest.h>
#include <mpi.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "policies/policy.hpp"
#include "render/camera.hpp"
#include "render/decomposition.hpp"
#include "render/workload.hpp"
#include "runtime/comm.hpp"
#include "session/session.hpp"
#include "tasks/cinema_sink.hpp"
#include "tasks/image_files.hpp"
#include "tasks/image_sink.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

// Whether a shared object whose file name starts with `prefix` is mapped.
bool mapped(const std::string& prefix) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const auto slash = line.find('/');
    if (slash == std::string::npos) continue;
    if (fs::path(line.substr(slash)).filename().string().rfind(prefix, 0) == 0) return true;
  }
  return false;
}

int threads() {
  int n = 0;
  for ([[maybe_unused]] const auto& task : fs::directory_iterator("/proc/self/task")) ++n;
  return n;
}

// The threads' names, for the failure message.
std::string thread_names() {
  std::string names;
  for (const auto& task : fs::directory_iterator("/proc/self/task")) {
    std::string name;
    std::getline(std::ifstream(task.path() / "comm"), name);
    names += " " + name;
  }
  return names;
}

StepInput test_step(const Comm& comm, const TriangleMesh& mesh, const Box& bounds) {
  StepInput step;
  step.mesh = mesh.view();
  step.bounds = bounds;
  step.views = make_views(CameraSetKind::cinema, 2 * comm.size(), bounds, 48, 32);
  step.width = 48;
  step.height = 32;
  return step;
}

TEST(PngHost, WritesPngWithoutLoadingOpenImageIOOrItsThreads) {
  Comm comm(MPI_COMM_WORLD);
  ASSERT_FALSE(mapped("libOpenImageIO")) << "mapped before the test began";
  const Box bounds{{-1, -1, -1}, {1, 1, 1}};
  const TriangleMesh mesh = build_workload(parse_workload("imbalanced"),
                                           Decomposition(comm.size(), 12, bounds), comm.rank());
  const SessionOptions options{.policy = find_policy("no-gather"), .threads = 2};
  const fs::path db = fs::temp_directory_path() /
                      ("cinesched_png_host_test_" + std::to_string(comm.size()) + ".cdb");
  if (comm.rank() == 0) fs::remove_all(db);
  MPI_Barrier(comm.handle());
  const int before = threads();
  int in_memory = 0, after_png = 0;
  {
    // First the threads a step leaves with its images in memory (oneTBB's
    // workers, whose count is oneTBB's business), then those of the same
    // step writing PNG files, which must be the same.
    Session session(MPI_COMM_WORLD, options);
    session.add_sink(callback_sink([](const ImageEvent&) {}));
    EXPECT_EQ(session.render(test_step(comm, mesh, bounds)).images, 2 * comm.size());
    in_memory = threads();
    session.add_sink(std::make_shared<CinemaSink>(db));
    EXPECT_EQ(session.render(test_step(comm, mesh, bounds)).images, 2 * comm.size());
    after_png = threads();
  }
  MPI_Barrier(comm.handle());
  // no-gather: image i is written by rank i mod P, so every rank wrote two.
  int pngs = 0;
  for (const auto& f : fs::recursive_directory_iterator(db)) pngs += f.path().extension() == ".png";
  EXPECT_EQ(pngs, 2 * comm.size());
  for (const char* library : {"libcinesched_codecs", "libOpenImageIO", "liblog4cplus"})
    EXPECT_FALSE(mapped(library)) << library << " is mapped on rank " << comm.rank();
  EXPECT_EQ(after_png, in_memory) << "rank " << comm.rank() << ": threads " << before
                                  << " before the Session, " << in_memory
                                  << " after a step with images in memory, " << after_png
                                  << " after a step that wrote PNG files:" << thread_names();

  // The control: an OpenEXR file loads the module and OpenImageIO with it.
  write_image_file(Image(ImageType::explorable, 4, 4),
                   db / ("control" + std::to_string(comm.rank()) + ".exr"));
  EXPECT_TRUE(mapped("libcinesched_codecs"));
  EXPECT_TRUE(mapped("libOpenImageIO"));
  if (comm.rank() == 0) {
    std::printf(
        "threads: %d before the Session, %d after a step in memory, %d after a step writing "
        "PNG, %d after one OpenEXR write\n",
        before, in_memory, after_png, threads());
  }
  MPI_Barrier(comm.handle());
  if (comm.rank() == 0) fs::remove_all(db);
}

}  // namespace
}  // namespace cinesched
