// IceT beside cinesched on the same sub-images (`cinesched render
// --dump-subimages DIR`): every rank reads its own DIR/rankNNNN.json and
// composites each image with IceT (radix-k, the whole image collected on rank
// 0, depth compositing, background 0) and with cinesched's radix-k (C(i) to
// rank 0, and the batch with no gather), checks that rank 0's IceT image
// equals cinesched's pixel for pixel, and times both. Rank 0 prints a table
// and one JSON line (`{"icet_compare": ...}`) for bench/icet_compare.sh.
//
//   mpiexec -n 2 build/bench/icet_compare --dump DIR [--passes 3]
//
// Built only where CMake finds an IceT install (docs/PERFORMANCE.md). Both
// compositors get what a renderer knows of its sub-image: IceT the rectangle
// of its non-background pixels (icetCompositeImage's valid-pixels viewport,
// its "active viewport"), cinesched the bands of rows Image::drawn() holds
// after a render. Times are per image: each rank's sum over the pass's
// images of the wall time, and of the thread CPU time, inside the call, the
// slowest rank's, divided by the images; a barrier precedes every call. Pass
// 1 is cold (first use of IceT's and cinesched's buffers), the last steady.
//
// IceT takes depth in [0, 1) with 1 as background; cinesched's depth is a
// distance with +inf as background. Scaling every depth by one power of two
// (the same on every rank) maps one to the other exactly and keeps their
// order, so both compositors choose the same fragment wherever depths
// differ.
#include <IceT.h>
#include <IceTMPI.h>
#include <mpi.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "composite/compositor.hpp"
#include "composite/shared_arena.hpp"
#include "render/image.hpp"
#include "runtime/comm.hpp"
#include "tasks/subimage_dump.hpp"

namespace {

namespace fs = std::filesystem;
using cinesched::Comm;
using cinesched::CompositeContext;
using cinesched::CompositeOptions;
using cinesched::CompositeStats;
using cinesched::Image;
using cinesched::ImageType;
using cinesched::kBackgroundDepth;
using cinesched::PixelRect;

// Narrows `image` to what its render would have recorded: the rectangle
// around its non-background pixels and, inside it, the bands of rows
// Image::drawn() keeps. Returns that rectangle.
PixelRect mark_drawn(Image& image) {
  const int w = image.width(), h = image.height();
  const std::span<const float> depth = std::as_const(image).depth();
  std::vector<int> x0(std::size_t(h), 0), x1(std::size_t(h), 0);
  PixelRect box{w, h, 0, 0};
  for (int y = 0; y < h; ++y) {
    int first = w, last = -1;
    for (int x = 0; x < w; ++x) {
      if (depth[std::size_t(y) * w + x] != kBackgroundDepth) {
        first = std::min(first, x);
        last = x;
      }
    }
    if (last < 0) continue;
    x0[std::size_t(y)] = first;
    x1[std::size_t(y)] = last + 1;
    box = {std::min(box.x0, first), std::min(box.y0, y), std::max(box.x1, last + 1), y + 1};
  }
  if (box.empty()) box = {};
  image.background_outside(box, cinesched::bands_of_rows(x0, x1));
  return box;
}

struct SubImages {
  std::vector<Image> images;  // in image-number order
  std::vector<PixelRect> boxes;
};

SubImages read_rank(const fs::path& dir, int rank) {
  char name[32];
  std::snprintf(name, sizeof name, "rank%04d.json", rank);
  std::ifstream in(dir / name);
  if (!in)
    throw std::runtime_error((dir / name).string() +
                             ": cannot read (wrong --dump, or "
                             "dumped with another rank count?)");
  const nlohmann::json index = nlohmann::json::parse(in);
  std::vector<std::pair<int, std::string>> entries;
  for (const auto& e : index.at("images")) {
    if (e.at("type").get<std::string>() != "static") {
      throw std::runtime_error((dir / name).string() +
                               ": only static images are compared (IceT composites RGBA8 "
                               "colour with float depth)");
    }
    entries.emplace_back(e.at("image").get<int>(), e.at("file").get<std::string>());
  }
  std::sort(entries.begin(), entries.end());
  SubImages out;
  for (const auto& [id, file] : entries) {
    out.images.push_back(cinesched::read_subimage(dir / file));
    out.boxes.push_back(mark_drawn(out.images.back()));
  }
  return out;
}

// What IceT reads: colour as RGBA bytes (plane 0's packing), depth scaled.
struct IceTInput {
  std::vector<std::uint32_t> colour;
  std::vector<float> depth;
  IceTInt viewport[4];
};

IceTInput icet_input(const Image& image, const PixelRect& box, float scale) {
  IceTInput in;
  const auto colour = image.plane(0);
  in.colour.assign(colour.begin(), colour.end());
  in.depth.resize(image.pixels());
  const std::span<const float> depth = image.depth();
  for (std::size_t p = 0; p < depth.size(); ++p) {
    in.depth[p] = depth[p] == kBackgroundDepth ? 1.0f : depth[p] * scale;
  }
  in.viewport[0] = box.x0;
  in.viewport[1] = box.y0;
  in.viewport[2] = box.x1 - box.x0;
  in.viewport[3] = box.y1 - box.y0;
  return in;
}

// The power of two that maps every rank's finite depths below 1, exactly.
float depth_scale(const Comm& comm, const std::vector<Image>& images) {
  float most = 0;
  for (const Image& image : images) {
    for (float d : image.depth()) {
      if (d != kBackgroundDepth) most = std::max(most, d);
    }
  }
  float all = 0;
  MPI_Allreduce(&most, &all, 1, MPI_FLOAT, MPI_MAX, comm.handle());
  int exponent = 0;
  std::frexp(all, &exponent);  // all = m * 2^exponent, m in [0.5, 1)
  const float scale = std::ldexp(1.0f, -exponent);
  for (const Image& image : images) {
    for (float d : image.depth()) {
      if (d != kBackgroundDepth && (d * scale) / scale != d) {
        throw std::runtime_error("a depth does not scale exactly into [0, 1)");
      }
    }
  }
  return scale;
}

// Wall time and this thread's CPU time (what the CLI's composite_seconds
// counts: the time a composite ran on a core, MPI's polling included).
struct Spent {
  double wall = 0, cpu = 0;
};

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

template <class F>
auto timed(Spent& spent, F&& f) {
  const double wall = MPI_Wtime(), cpu = thread_cpu_seconds();
  auto result = f();
  spent.cpu += thread_cpu_seconds() - cpu;
  spent.wall += MPI_Wtime() - wall;
  return result;
}

// The slowest rank's sum, per image, in ms.
double ms_per_image(const Comm& comm, double seconds, std::size_t images) {
  double slowest = 0;
  MPI_Allreduce(&seconds, &slowest, 1, MPI_DOUBLE, MPI_MAX, comm.handle());
  return 1e3 * slowest / double(std::max<std::size_t>(images, 1));
}

struct Pass {
  // Wall and CPU ms per image of IceT's default (colour alone collected),
  // of IceT with depth collected too (as cinesched's C(i) does), of C(i)
  // and of the no-gather batch.
  Spent icet, icet_depth, ci, batch;
  // The same through the node-shared arena (sub-images and outputs in it).
  Spent ci_shared, batch_shared;
  std::size_t shared_mismatched = 0;  // pixels where the two paths' C(i) differ (rank 0)
  // IceT's own phase timers (icetGetDoublev ICET_*_TIME after each call) of
  // its default run, summed over the images, seconds: compress (encoding
  // active pixels), interlace, blend (compare depths), collect (the gather
  // to rank 0) and composite (the whole of icetCompositeImage's compositing).
  double icet_compress = 0, icet_interlace = 0, icet_blend = 0, icet_collect = 0,
         icet_composite = 0;
  std::size_t mismatched = 0;  // pixels, over every image and both IceT runs (rank 0)
  std::size_t depth_ties = 0;  // pixels where ranks' fragments lie at equal depth
};

// Pixels where IceT's image differs from cinesched's in colour (and in
// depth, when IceT's image has it).
std::size_t mismatches(const Image& ours, IceTImage theirs, float scale) {
  const IceTUByte* colour = icetImageGetColorcub(theirs);
  const bool has_depth = icetImageGetDepthFormat(theirs) == ICET_IMAGE_DEPTH_FLOAT;
  const IceTFloat* depth = has_depth ? icetImageGetDepthcf(theirs) : nullptr;
  const auto our_colour = ours.plane(0);
  const auto our_depth = ours.depth();
  std::size_t n = 0;
  for (std::size_t p = 0; p < ours.pixels(); ++p) {
    std::uint32_t c = 0;
    for (int k = 0; k < 4; ++k) c |= std::uint32_t(colour[4 * p + k]) << (8 * k);
    const float d = our_depth[p] == kBackgroundDepth ? 1.0f : our_depth[p] * scale;
    n += (c != our_colour[p] || (depth && d != depth[p])) ? 1 : 0;
  }
  return n;
}

// Pixels of image i where two ranks' fragments lie at the same depth (where
// the winner is a convention: cinesched's lower rank, IceT's order of
// arrival). Collective; the count is rank 0's.
std::size_t ties(const Comm& comm, const Image& mine) {
  const std::size_t n = mine.pixels();
  std::vector<float> all(comm.rank() == 0 ? n * std::size_t(comm.size()) : 0);
  MPI_Gather(std::as_const(mine).depth().data(), int(n), MPI_FLOAT, all.data(), int(n), MPI_FLOAT,
             0, comm.handle());
  std::size_t tied = 0;
  if (comm.rank() != 0) return 0;
  for (std::size_t p = 0; p < n; ++p) {
    float nearest = kBackgroundDepth;
    int at_nearest = 0;
    for (int r = 0; r < comm.size(); ++r) {
      const float d = all[std::size_t(r) * n + p];
      if (d < nearest) {
        nearest = d;
        at_nearest = 1;
      } else if (d == nearest && d != kBackgroundDepth) {
        ++at_nearest;
      }
    }
    tied += at_nearest > 1 ? 1 : 0;
  }
  return tied;
}

int run(const Comm& comm, const fs::path& dir, int passes) {
  SubImages mine = read_rank(dir, comm.rank());
  std::size_t n = mine.images.size(), most = n;
  MPI_Allreduce(MPI_IN_PLACE, &most, 1, MPI_UNSIGNED_LONG, MPI_MAX, comm.handle());
  std::size_t least = n;
  MPI_Allreduce(MPI_IN_PLACE, &least, 1, MPI_UNSIGNED_LONG, MPI_MIN, comm.handle());
  if (most != least || n == 0) {
    if (comm.rank() == 0) std::fprintf(stderr, "ranks dumped different image counts\n");
    return 1;
  }
  const int width = mine.images[0].width(), height = mine.images[0].height();
  const float scale = depth_scale(comm, mine.images);
  std::vector<IceTInput> inputs;
  for (std::size_t i = 0; i < n; ++i)
    inputs.push_back(icet_input(mine.images[i], mine.boxes[i], scale));

  // IceT: one context on a duplicate of the communicator.
  MPI_Comm icet_mpi;
  MPI_Comm_dup(comm.handle(), &icet_mpi);
  IceTCommunicator icet_comm = icetCreateMPICommunicator(icet_mpi);
  IceTContext context = icetCreateContext(icet_comm);
  icetDiagnostics(ICET_DIAG_ERRORS | ICET_DIAG_ALL_NODES);
  icetResetTiles();
  icetAddTile(0, 0, width, height, 0);
  icetSetColorFormat(ICET_IMAGE_COLOR_RGBA_UBYTE);
  icetSetDepthFormat(ICET_IMAGE_DEPTH_FLOAT);
  icetCompositeMode(ICET_COMPOSITE_MODE_Z_BUFFER);
  icetStrategy(ICET_STRATEGY_SEQUENTIAL);
  icetSingleImageStrategy(ICET_SINGLE_IMAGE_STRATEGY_RADIXK);
  icetEnable(ICET_COLLECT_IMAGES);
  const IceTFloat background[4] = {0, 0, 0, 0};

  // cinesched: radix-k with its default factors (IceT's target k = 8), the
  // outputs recycled as a Session recycles them.
  CompositeContext ours(comm);
  std::vector<Image> spare;
  ours.new_image = [&spare](ImageType t, int w, int h) {
    for (auto it = spare.begin(); it != spare.end(); ++it) {
      if (it->type() == t && it->width() == w && it->height() == h) {
        Image image = std::move(*it);
        spare.erase(it);
        return image;
      }
    }
    return Image::for_overwrite(t, w, h);
  };
  // The checked pass keeps every C(i) output: mapped here, so that its
  // composites pay no more page faults than the steady ones before it.
  for (std::size_t i = 0; i < n; ++i) spare.emplace_back(ImageType::static_color, width, height);
  CompositeOptions options;
  options.algorithm = cinesched::CompositorKind::radix_k;
  std::vector<const Image*> locals;
  for (const Image& image : mine.images) locals.push_back(&image);
  const std::vector<int> owners = cinesched::default_owners(int(n), comm.size());

  // The in-place path: the same sub-images copied into a node-shared arena
  // with room for the outputs of every image on one rank, recycled as above.
  CompositeContext shared(comm);
  const std::size_t image_room =
      (cinesched::image_bytes(ImageType::static_color, width, height) + 63) / 64 * 64;
  if (!shared.share_node_memory(2 * n * image_room)) {
    throw std::runtime_error("the ranks are not on one node: no shared-memory composite");
  }
  std::vector<Image> shared_locals;
  for (const Image& image : mine.images) {
    shared_locals.push_back(*shared.shared_arena()->try_copy(image));
  }
  std::vector<const Image*> shared_ptrs;
  for (const Image& image : shared_locals) shared_ptrs.push_back(&image);
  CompositeOptions shared_options = options;
  shared_options.transport = cinesched::CompositeTransport::shared;
  // Outputs recycled without clearing, as a Session's pool hands them back:
  // the in-place path writes only their drawn bands and the sub-images'.
  std::vector<Image> shared_spare;
  shared.new_image = [](ImageType, int, int) -> Image {
    throw std::logic_error("the shared path took an image from new_image");
  };
  shared.new_shared_image = [&](ImageType t, int w, int h) -> std::optional<Image> {
    for (auto it = shared_spare.begin(); it != shared_spare.end(); ++it) {
      if (it->type() == t && it->width() == w && it->height() == h) {
        Image image = std::move(*it);
        shared_spare.erase(it);
        return image;
      }
    }
    return shared.shared_arena()->try_take(t, w, h);
  };

  std::vector<Pass> results;
  for (int pass = 0; pass < passes; ++pass) {
    Pass r;
    const bool check = pass == passes - 1;
    Spent icet_s, ci_s, batch_s;
    // One compositor at a time over every image, so that each reads inputs
    // the one before has evicted from the caches (20 images of 1024x768 are
    // 4x the L3 here), as after a render.
    std::vector<std::optional<Image>> composited(n);
    for (std::size_t i = 0; i < n; ++i) {
      MPI_Barrier(comm.handle());
      CompositeStats stats;
      composited[i] = timed(ci_s, [&] {
        return cinesched::composite_image(ours, mine.images[i], 0, options, stats);
      });
      if (!check && composited[i]) spare.push_back(std::move(*composited[i]));
    }
    Spent ci_shared_s, batch_shared_s;
    for (std::size_t i = 0; i < n; ++i) {
      MPI_Barrier(comm.handle());
      CompositeStats stats;
      std::optional<Image> out = timed(ci_shared_s, [&] {
        return cinesched::composite_image(shared, shared_locals[i], 0, shared_options, stats);
      });
      if (check && out && composited[i]) {
        r.shared_mismatched += *out == *composited[i] ? 0 : 1;
      }
      if (out) shared_spare.push_back(std::move(*out));
    }
    {
      MPI_Barrier(comm.handle());
      CompositeStats stats;
      std::vector<Image> owned_shared = timed(batch_shared_s, [&] {
        return cinesched::multi_composite(shared, shared_ptrs, owners, shared_options, stats);
      });
      for (Image& image : owned_shared) shared_spare.push_back(std::move(image));
    }
    Spent icet_depth_s;
    for (bool with_depth : {false, true}) {
      if (with_depth) {
        icetDisable(ICET_COMPOSITE_ONE_BUFFER);
      } else {
        icetEnable(ICET_COMPOSITE_ONE_BUFFER);
      }
      for (std::size_t i = 0; i < n; ++i) {
        const IceTInput& in = inputs[i];
        MPI_Barrier(comm.handle());
        // Valid until IceT's next composite: checked at once.
        IceTImage result = timed(with_depth ? icet_depth_s : icet_s, [&] {
          return icetCompositeImage(in.colour.data(), in.depth.data(), in.viewport, nullptr,
                                    nullptr, background);
        });
        if (!with_depth) {
          auto add = [](double& sum, IceTEnum timer) {
            IceTDouble t = 0;
            icetGetDoublev(timer, &t);
            sum += t;
          };
          add(r.icet_compress, ICET_COMPRESS_TIME);
          add(r.icet_interlace, ICET_INTERLACE_TIME);
          add(r.icet_blend, ICET_BLEND_TIME);
          add(r.icet_collect, ICET_COLLECT_TIME);
          add(r.icet_composite, ICET_COMPOSITE_TIME);
        }
        if (!check || comm.rank() != 0) continue;
        if (icetImageGetWidth(result) != width || icetImageGetHeight(result) != height) {
          throw std::runtime_error("IceT's image on rank 0 is not the whole image");
        }
        if (with_depth && icetImageGetDepthFormat(result) != ICET_IMAGE_DEPTH_FLOAT) {
          throw std::runtime_error("IceT's image on rank 0 has no depth");
        }
        r.mismatched += mismatches(*composited[i], result, scale);
      }
    }
    if (check) {
      for (std::size_t i = 0; i < n; ++i) {
        r.depth_ties += ties(comm, mine.images[i]);
        if (composited[i]) spare.push_back(std::move(*composited[i]));
      }
    }
    MPI_Barrier(comm.handle());
    CompositeStats stats;
    std::vector<Image> owned = timed(
        batch_s, [&] { return cinesched::multi_composite(ours, locals, owners, options, stats); });
    for (Image& image : owned) spare.push_back(std::move(image));

    auto per_image = [&](const Spent& s) {
      return Spent{ms_per_image(comm, s.wall, n), ms_per_image(comm, s.cpu, n)};
    };
    for (double* t :
         {&r.icet_compress, &r.icet_interlace, &r.icet_blend, &r.icet_collect, &r.icet_composite}) {
      *t = ms_per_image(comm, *t, n);
    }
    r.icet = per_image(icet_s);
    r.icet_depth = per_image(icet_depth_s);
    r.ci = per_image(ci_s);
    r.batch = per_image(batch_s);
    r.ci_shared = per_image(ci_shared_s);
    r.batch_shared = per_image(batch_shared_s);
    results.push_back(r);
  }
  shared_spare.clear();
  shared_locals.clear();
  icetDestroyContext(context);
  icetDestroyMPICommunicator(icet_comm);
  MPI_Comm_free(&icet_mpi);

  if (comm.rank() == 0) {
    std::printf("%zu images %dx%d, %d ranks; ms per image (slowest rank's sum / images)\n", n,
                width, height, comm.size());
    std::printf("%-5s %15s %17s %15s %16s %15s %15s %10s %11s %10s %11s\n", "pass", "IceT",
                "IceT with depth", "cinesched C(i)", "batch no-gather", "C(i) shared",
                "batch shared", "C(i)/IceT", "batch/IceT", "shared C(i)", "shared batch");
    std::printf("%-5s %15s %17s %15s %16s %15s %15s %10s %11s %10s %11s\n", "", "wall (cpu)",
                "wall (cpu)", "wall (cpu)", "wall (cpu)", "wall (cpu)", "wall (cpu)", "wall",
                "wall", "/IceT", "/IceT");
    nlohmann::json out = nlohmann::json::array();
    auto both = [](const Spent& s) {
      char text[32];
      std::snprintf(text, sizeof text, "%.3f (%.3f)", s.wall, s.cpu);
      return std::string(text);
    };
    for (std::size_t p = 0; p < results.size(); ++p) {
      const Pass& r = results[p];
      std::printf("%-5zu %15s %17s %15s %16s %15s %15s %10.2f %11.2f %10.2f %11.2f\n", p + 1,
                  both(r.icet).c_str(), both(r.icet_depth).c_str(), both(r.ci).c_str(),
                  both(r.batch).c_str(), both(r.ci_shared).c_str(), both(r.batch_shared).c_str(),
                  r.ci.wall / r.icet.wall, r.batch.wall / r.icet.wall,
                  r.ci_shared.wall / r.icet.wall, r.batch_shared.wall / r.icet.wall);
      out.push_back({{"pass", p + 1},
                     {"icet_ms", r.icet.wall},
                     {"icet_cpu_ms", r.icet.cpu},
                     {"icet_with_depth_ms", r.icet_depth.wall},
                     {"icet_with_depth_cpu_ms", r.icet_depth.cpu},
                     {"ci_ms", r.ci.wall},
                     {"ci_cpu_ms", r.ci.cpu},
                     {"batch_ms", r.batch.wall},
                     {"batch_cpu_ms", r.batch.cpu},
                     {"ci_shared_ms", r.ci_shared.wall},
                     {"ci_shared_cpu_ms", r.ci_shared.cpu},
                     {"batch_shared_ms", r.batch_shared.wall},
                     {"batch_shared_cpu_ms", r.batch_shared.cpu},
                     {"icet_phases_ms",
                      {{"compress", r.icet_compress},
                       {"interlace", r.icet_interlace},
                       {"blend", r.icet_blend},
                       {"collect", r.icet_collect},
                       {"composite", r.icet_composite}}}});
    }
    const Pass& last = results.back();
    std::printf(
        "IceT's phase timers, last pass, slowest rank, ms per image: compress %.3f, interlace "
        "%.3f, blend %.3f, collect %.3f, composite %.3f (of %.3f wall)\n",
        last.icet_compress, last.icet_interlace, last.icet_blend, last.icet_collect,
        last.icet_composite, last.icet.wall);
    std::printf(
        "mismatched pixels (IceT, colour alone and with depth, against cinesched's C(i), last "
        "pass): %zu of 2 x %zu; pixels where ranks' fragments tie in depth: %zu\n",
        last.mismatched, n * std::size_t(width) * std::size_t(height), last.depth_ties);
    std::printf("images where the shared path's C(i) differs from the message path's: %zu of %zu\n",
                last.shared_mismatched, n);
    std::printf("%s\n", nlohmann::json{{"icet_compare",
                                        {{"images", n},
                                         {"width", width},
                                         {"height", height},
                                         {"ranks", comm.size()},
                                         {"mismatched_pixels", last.mismatched},
                                         {"shared_mismatched_images", last.shared_mismatched},
                                         {"depth_ties", last.depth_ties},
                                         {"passes", out}}}}
                            .dump()
                            .c_str());
    return last.mismatched == 0 && last.shared_mismatched == 0 ? 0 : 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int code = 0;
  {
    const Comm comm(MPI_COMM_WORLD);
    CLI::App app("IceT beside cinesched on the sub-images of `cinesched render --dump-subimages`");
    std::string dump;
    int passes = 3;
    app.add_option("--dump", dump, "the --dump-subimages directory (rankNNNN.json per rank)")
        ->required();
    app.add_option("--passes", passes, "composite every image this many times, 1..100")
        ->capture_default_str()
        ->check(CLI::Range(1, 100));
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      if (comm.rank() == 0) app.exit(e);
      MPI_Finalize();
      return e.get_exit_code() == 0 ? 0 : 2;
    }
    try {
      code = run(comm, dump, passes);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "rank %d: %s\n", comm.rank(), e.what());
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
    int worst = 0;
    MPI_Allreduce(&code, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    code = worst;
  }
  MPI_Finalize();
  return code;
}
