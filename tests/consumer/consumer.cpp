// A downstream project: finds an installed cinesched, includes the umbrella
// header as documented beside headers of its own with the library's names
// (host/), renders one step of PNG images with the default policy, which
// loads no codec module, then one of OpenEXR images, and checks that the
// library and its codec module were loaded from `prefix` (argv[2]), wherever
// that prefix was moved to, never from the build tree.
#include <mpi.h>

// While cinesched's headers are read, the host's of the same names refuse
// to be (host/*).
#define CONSUMER_IN_CINESCHED
#include <cinesched/cinesched.hpp>
#undef CONSUMER_IN_CINESCHED

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "composite/compositor.hpp"
#include "policies/policy.hpp"
#include "render/camera.hpp"
#include "render/geometry.hpp"
#include "render/image.hpp"
#include "runtime/comm.hpp"
#include "runtime/error.hpp"
#include "runtime/log.hpp"
#include "runtime/logger.hpp"
#include "session/session.hpp"
#include "tasks/image_sink.hpp"
#include "tasks/policy.hpp"

namespace {

// The file the shared object whose name starts with `name` was mapped from, or "".
std::string mapped_from(const std::string& name) {
  std::ifstream maps("/proc/self/maps");
  std::string line, found;
  while (std::getline(maps, line)) {
    const auto slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::filesystem::path file = line.substr(slash);
    if (file.filename().string().rfind(name, 0) == 0) found = file.string();
  }
  return found;
}

int threads() {
  int n = 0;
  for ([[maybe_unused]] const auto& task : std::filesystem::directory_iterator("/proc/self/task"))
    ++n;
  return n;
}

bool under(const std::string& file, const std::filesystem::path& prefix) {
  if (file.empty()) return false;
  const std::string dir = std::filesystem::canonical(file).parent_path().string();
  return dir == std::filesystem::canonical(prefix / "lib").string();
}

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  int code = 0;
  try {
    if (argc != 3) throw std::runtime_error("usage: consumer <database> <prefix>");
    // The host's headers are its own.
    if (std::string(host::runtime_log_hpp()) != "host runtime/log.hpp") code = 1;
    // The default policy is no-gather, as in Python.
    if (cinesched::SessionOptions{}.policy.name != "no-gather") {
      std::fprintf(stderr, "default policy %s\n", cinesched::SessionOptions{}.policy.name.data());
      code = 1;
    }
    const int threads_before = threads();
    std::vector<float> positions = {-0.5f, -0.5f, 0, 0.5f, -0.5f, 0, 0, 0.5f, 0};
    std::vector<unsigned> indices = {0, 1, 2};
    cinesched::StepInput step;
    step.mesh = {positions, indices, {}};
    step.views = cinesched::make_views(cinesched::CameraSetKind::cinema, 3, step.bounds, 32, 32);
    step.width = step.height = 32;
    {
      cinesched::Session session(MPI_COMM_WORLD);
      session.add_sink(std::make_shared<cinesched::CinemaSink>(argv[1]));
      const cinesched::StepReport report = session.render(step);
      if (report.images != 3) code = 1;
    }
    // no-gather: image i is written by rank i mod P, so every rank of up to
    // 3 wrote a PNG, which needs neither the codec module nor OpenImageIO,
    // nor the threads of its dependencies (log4cplus's 4): at most oneTBB's
    // one worker stays.
    const int threads_after = threads();
    for (const char* name : {"libcinesched_codecs.so", "libOpenImageIO", "liblog4cplus"}) {
      if (!mapped_from(name).empty()) {
        std::fprintf(stderr, "rank %d: %s mapped after writing PNG only\n", rank, name);
        code = 1;
      }
    }
    if (threads_after - threads_before > 1) {
      std::fprintf(stderr, "rank %d: %d threads before the Session, %d after\n", rank,
                   threads_before, threads_after);
      code = 1;
    }
    // An explorable database (OpenEXR) loads the codec module: from the prefix.
    step.type = cinesched::ImageType::explorable;
    {
      cinesched::Session session(MPI_COMM_WORLD);
      const auto exr = std::filesystem::path(argv[1]).replace_extension("explorable.cdb");
      session.add_sink(std::make_shared<cinesched::CinemaSink>(exr));
      if (session.render(step).images != 3) code = 1;
    }
    const std::string library = mapped_from("libcinesched.so");
    const std::string codecs = mapped_from("libcinesched_codecs.so");
    if (!under(library, argv[2]) || !under(codecs, argv[2])) {
      std::fprintf(stderr, "rank %d: library from '%s', codecs from '%s', not %s/lib\n", rank,
                   library.c_str(), codecs.c_str(), argv[2]);
      code = 1;
    }
    if (rank == 0) {
      std::printf(
          "consumer rendered 3 PNG images with %d threads before and %d after, no codecs "
          "loaded; 3 OpenEXR images with the library and codecs from %s/lib\n",
          threads_before, threads_after, argv[2]);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank %d: %s\n", rank, e.what());
    code = 1;
  }
  MPI_Finalize();
  return code;
}
