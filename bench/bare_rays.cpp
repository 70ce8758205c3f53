// One rank's block of a mesh file, split as `cinesched render --workload
// mesh:FILE` splits it among --ranks ranks (render/workload.hpp,
// workload_geometry), rendered for the same camera set and resolution by a
// bare Embree loop over the same culled rays (bench/bare_embree.hpp) and by
// the Renderer, on one thread as each rank of a 2-rank run on 2 cores has.
// The ratio bare / Renderer is the render ratio bench/throughput.sh reports.
//
//   bare_rays --mesh wavelet.ply --ranks 2 --rank 0 --views 40 --resolution 1024x1024
//       [--type static|explorable] [--camera cinema] [--cells 64] [--passes 3] [--json]
//
// Each pass times every view with the bare loop, then with the Renderer;
// the median pass is reported, after one untimed pass of each (BVH caches,
// the image's first touch).
#include <tbb/task_arena.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench/bare_embree.hpp"
#include "bench/median.hpp"
#include "render/camera.hpp"
#include "render/image.hpp"
#include "render/renderer.hpp"
#include "render/workload.hpp"

namespace {

using namespace cinesched;
using Clock = std::chrono::steady_clock;

using bench::median;

bool parse_resolution(const std::string& text, int& width, int& height) {
  char x = 0;
  char rest = 0;
  return std::sscanf(text.c_str(), "%d%c%d%c", &width, &x, &height, &rest) == 3 && x == 'x' &&
         width > 0 && height > 0 && width <= 16384 && height <= 16384;
}

}  // namespace

int main(int argc, char** argv) {
  std::string mesh_path, resolution = "1024x1024", type_name = "static", camera = "cinema";
  int ranks = 2, rank = 0, views = 40, cells = 64, passes = 3;
  bool json = false;
  CLI::App app{"Bare Embree against the Renderer on one rank's block of a mesh file"};
  app.add_option("--mesh", mesh_path, "PLY, OBJ or STL file (as render --workload mesh:FILE)")
      ->required();
  app.add_option("--ranks", ranks, "ranks the mesh is split among")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--rank", rank, "the rank whose block is rendered")->capture_default_str();
  app.add_option("--views", views, "views of the camera set (render --images)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--resolution", resolution, "WxH")->capture_default_str();
  app.add_option("--type", type_name, "static | explorable (the Renderer's image)")
      ->capture_default_str()
      ->check(CLI::IsMember({"static", "explorable"}));
  app.add_option("--camera", camera, "cinema | inverse-cinema | surface")->capture_default_str();
  app.add_option("--cells", cells, "cells per axis of the block grid (render --cells)")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--passes", passes, "timed passes over the views")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_flag("--json", json, "one JSON object instead of the text line");
  int width = 0, height = 0;
  try {
    app.parse(argc, argv);
    if (!parse_resolution(resolution, width, height))
      throw CLI::ValidationError("--resolution", "expected WxH, got '" + resolution + "'");
    if (rank < 0 || rank >= ranks)
      throw CLI::ValidationError("--rank", "must be in 0.." + std::to_string(ranks - 1));
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    const CameraSetKind kind = parse_camera_set(camera);
    const ImageType type = type_name == "static" ? ImageType::static_color : ImageType::explorable;
    // As WorkloadStep: the file's domain decomposed (the default domain is
    // for the synthetic workloads only), the camera set over that domain.
    const RankGeometry geometry = workload_geometry(parse_workload("mesh:" + mesh_path),
                                                    Box{{0, 0, 0}, {1, 1, 1}}, ranks, cells, rank);
    const std::vector<View> set =
        make_views(kind, views, geometry.decomposition.domain(), width, height);
    if (geometry.triangles.triangle_count() == 0) {
      std::fprintf(stderr, "bare_rays: rank %d of %d owns no triangles of %s\n", rank, ranks,
                   mesh_path.c_str());
      return 1;
    }

    tbb::task_arena arena(1);
    std::unique_ptr<BareEmbree> bare;
    std::unique_ptr<Renderer> renderer;
    arena.execute([&] {
      bare = std::make_unique<BareEmbree>(geometry.triangles);
      renderer = std::make_unique<Renderer>(geometry.triangles);
    });
    Image image(type, width, height);
    std::size_t hits = 0;
    auto bare_pass = [&] {
      hits = 0;
      const auto t0 = Clock::now();
      arena.execute([&] {
        for (const View& v : set) hits += bare->trace(v, width, height);
      });
      return std::chrono::duration<double>(Clock::now() - t0).count();
    };
    auto renderer_pass = [&] {
      const auto t0 = Clock::now();
      arena.execute([&] {
        for (const View& v : set) renderer->render(v, image);
      });
      return std::chrono::duration<double>(Clock::now() - t0).count();
    };
    bare_pass();
    renderer_pass();
    std::vector<double> bare_seconds, renderer_seconds;
    for (int p = 0; p < passes; ++p) {
      bare_seconds.push_back(bare_pass());
      renderer_seconds.push_back(renderer_pass());
    }
    const double b = median(bare_seconds) / views, r = median(renderer_seconds) / views;
    const double hit_share = double(hits) / (double(views) * width * height);
    if (json) {
      std::printf(
          "{\"rank\": %d, \"ranks\": %d, \"triangles\": %zu, \"views\": %d, \"width\": %d, "
          "\"height\": %d, \"type\": \"%s\", \"passes\": %d, \"hit_share\": %.6f, "
          "\"bare_seconds_per_image\": %.9f, \"renderer_seconds_per_image\": %.9f, "
          "\"render_ratio\": %.6f}\n",
          rank, ranks, geometry.triangles.triangle_count(), views, width, height, type_name.c_str(),
          passes, hit_share, b, r, b / r);
    } else {
      std::printf(
          "rank %d of %d: %zu triangles, %d %s views at %dx%d, %.1f %% of rays hit: "
          "bare Embree %.3f ms/image, Renderer %.3f ms/image, render ratio %.3f "
          "(median of %d passes, 1 thread)\n",
          rank, ranks, geometry.triangles.triangle_count(), views, camera.c_str(), width, height,
          100 * hit_share, 1e3 * b, 1e3 * r, b / r, passes);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bare_rays: %s\n", e.what());
    return 1;
  }
  return 0;
}
