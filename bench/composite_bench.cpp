// Composite throughput against the machine's bounds, as a plain MPI program
// (Google Benchmark's main does not fit mpiexec: every rank would time and
// print on its own). Rank 0 prints one table.
//
//   mpiexec -n 2 bench/composite_bench [--size 1024] [--quick] [--cache-mib 2048]
//                                       [--warm-heap] [--chunk-words W] [--only TYPE/ALGORITHM]
//                                       [--transport messages|shared] [--inputs K]
//
// --inputs K: each rank's sub-images of consecutive images cycle through K
// distinct ones (default 1: one sub-image stands for every image, and stays
// in the cache between composites, which flatters C(i) most). With K = 8 a
// composite reads sub-images no earlier one left in the 32 MiB L3, as in a
// run whose images are rendered before they are composited. The "same
// bytes: loop" rows move the bytes a composite must touch with a plain loop
// (stream_image()); measured here they are no bound (composites beat them),
// so "x loop" compares with that loop, and the bound is the memcpy rate
// printed first.
//
// --transport shared composites in place through a node-shared arena
// (composite/shared_arena.hpp) holding the sub-image and every output of
// the largest batch; the model column is the message path's.
// --cache-mib sets what the CompositeContext's buffer pool keeps (256 MiB by
// default; a 40-image explorable batch on 2 ranks works on ~1 GiB). The
// output images are new allocations on every call, and glibc hands freed
// memory back to the kernel, so each call pays a page fault per 4 KiB of
// output; under this VM a fault costs ~10 us. --warm-heap stops that
// (mallopt M_TRIM_THRESHOLD / M_MMAP_THRESHOLD), as a long-running
// process would arrange.
//
// Per row: ms per image (max over ranks, best of the repetitions: the
// machine is shared, and the best run is the one least disturbed); image GB/s
// = n * image bytes / time (image data composited per second); wire GB/s =
// the busiest rank's max(sent, received) bytes / time; "% MPI" compares wire
// GB/s with the MPI_Sendrecv bandwidth measured here between ranks 0 and 1;
// "model ms" is what the composite model's shared-memory preset predicts for
// the row. Last, the compositing and scan rates that fit every row
// (fit_network): the model's rates for collectives that run alone, one rank
// per core, where the preset's are fitted to traces whose collectives share
// a core with renders and writes. The "silhouettes" rows composite a disc per
// rank, the compositor reading the rows its square spans or only the bands
// of its rows' columns (Image::drawn()).
#include <emmintrin.h>
#include <malloc.h>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "composite/composite_cost.hpp"
#include "composite/compositor.hpp"
#include "composite/registry.hpp"
#include "composite/shared_arena.hpp"
#include "render/image.hpp"
#include "runtime/comm.hpp"

namespace {

using cinesched::Comm;
using cinesched::CompositeOptions;
using cinesched::CompositeStats;
using cinesched::Image;
using cinesched::ImageType;

double now() { return MPI_Wtime(); }

double best(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }

// Every pixel active (the bandwidth worst case: run-length encoding saves
// nothing), depths random so each rank wins about 1/P of the pixels.
Image dense_subimage(ImageType type, int size, int rank) {
  Image image(type, size, size);
  std::mt19937 rng(1234u + unsigned(rank));
  std::uniform_real_distribution<float> depth(1.0f, 2.0f);
  for (float& d : image.depth()) d = depth(rng);
  for (int k = 0; k < image.planes(); ++k) {
    for (std::uint32_t& w : image.plane(k)) w = rng();
  }
  return image;
}

// A block's footprint as a render leaves it: a band of 1/8 of the rows (a
// different band on each rank) dense, the rest background, and written()
// that band. With `whole`, written() is the whole image, as before renders
// kept it: the compositor then reads every pixel to find the band.
int band_first_row(int size, int rank) { return (rank * size / 8) % size; }

Image footprint_subimage(ImageType type, int size, int rank, bool whole) {
  Image image(type, size, size);
  const int y0 = band_first_row(size, rank), y1 = std::min(size, y0 + size / 8);
  std::mt19937 rng(99u + unsigned(rank));
  std::uniform_real_distribution<float> depth(1.0f, 2.0f);
  auto d = image.depth();
  for (std::size_t p = std::size_t(y0) * size; p < std::size_t(y1) * size; ++p) d[p] = depth(rng);
  for (int k = 0; k < image.planes(); ++k) {
    auto w = image.plane(k);
    for (std::size_t p = std::size_t(y0) * size; p < std::size_t(y1) * size; ++p) w[p] = rng();
  }
  if (!whole) image.background_outside({0, y0, size, y1});
  return image;
}

// A silhouette as a render leaves it: a disc of radius size/4 (centred
// differently on each rank) active, written() its bounding square, and with
// `bands` drawn() its rows' columns as the renderer records them; without,
// the compositor reads the square's whole rows (its written span).
Image disc_subimage(ImageType type, int size, int rank, bool bands) {
  Image image(type, size, size);
  const int r = size / 4, cx = size / 2 + (rank % 2 ? r / 2 : -r / 2), cy = size / 2;
  std::mt19937 rng(7u + unsigned(rank));
  std::uniform_real_distribution<float> depth(1.0f, 2.0f);
  std::vector<int> x0(size, size), x1(size, 0);
  auto d = image.depth();
  for (int y = cy - r; y < cy + r; ++y) {
    const int half = int(std::sqrt(double(r) * r - double(y - cy) * (y - cy)));
    x0[y] = cx - half;
    x1[y] = cx + half;
    for (int x = x0[y]; x < x1[y]; ++x) {
      const std::size_t p = std::size_t(y) * size + x;
      d[p] = depth(rng);
      for (int k = 0; k < image.planes(); ++k) image.plane(k)[p] = rng();
    }
  }
  const cinesched::PixelRect square{cx - r, cy - r, cx + r, cy + r};
  if (bands) {
    image.background_outside(square, cinesched::bands_of_rows(x0, x1));
  } else {
    image.background_outside({0, square.y0, size, square.y1});
  }
  return image;
}

double memcpy_gbs(std::size_t bytes, int reps) {
  std::vector<char> a(bytes, 1), b(bytes, 2);
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const double t0 = now();
    std::memcpy(b.data(), a.data(), bytes);
    t.push_back(now() - t0);
    a[r % bytes] = b[(r * 7) % bytes];  // keep the copies observable
  }
  return double(bytes) / *std::min_element(t.begin(), t.end()) / 1e9;
}

// Bytes per second one way while ranks 0 and 1 exchange `bytes` each way.
double sendrecv_gbs(const Comm& comm, std::size_t bytes, int reps) {
  std::vector<char> out(bytes, 1), in(bytes, 0);
  std::vector<double> t;
  for (int r = 0; r < reps + 1; ++r) {
    comm.barrier();
    const double t0 = now();
    if (comm.rank() < 2) {
      const int peer = 1 - comm.rank();
      MPI_Sendrecv(out.data(), int(bytes), MPI_BYTE, peer, 7, in.data(), int(bytes), MPI_BYTE, peer,
                   7, comm.handle(), MPI_STATUS_IGNORE);
    }
    double dt = now() - t0;
    MPI_Allreduce(MPI_IN_PLACE, &dt, 1, MPI_DOUBLE, MPI_MAX, comm.handle());
    if (r > 0) t.push_back(dt);  // the first exchange maps the buffers
  }
  return double(bytes) / best(t) / 1e9;
}

// What a composite must at least move per image: every rank reads its share
// of the rows of P sub-images (every plane) and writes that share of one
// output, here as XOR (a loop bound by memory only; no comparison). P
// distinct sub-images of this rank's ring stand for the P ranks' (the same
// bytes from the same memory). With `streaming`, the output is written with
// non-temporal stores, which skip reading its lines before writing them.
void stream_image(std::span<const Image> ring, std::size_t first_input, Image& out, int ranks,
                  int rank, bool streaming) {
  const std::size_t w = std::size_t(out.width()), h = std::size_t(out.height());
  const std::size_t y0 = h * std::size_t(rank) / std::size_t(ranks);
  const std::size_t y1 = h * std::size_t(rank + 1) / std::size_t(ranks);
  auto* block = static_cast<std::uint32_t*>(const_cast<void*>(out.block()));
  const std::size_t planes = std::size_t(1 + out.planes());
  auto input = [&](int q, std::size_t at) {
    return static_cast<const std::uint32_t*>(
               ring[(first_input + std::size_t(q)) % ring.size()].block()) +
           at;
  };
  // Row by row, every plane of a row in turn, as composite_rows walks them;
  // two inputs in one pass, more folded into the row in L1 (each input is
  // read once from memory).
  std::vector<std::uint32_t> fold(ranks > 2 ? w : 0);
  for (std::size_t y = y0; y < y1; ++y) {
    for (std::size_t k = 0; k < planes; ++k) {
      const std::size_t at = k * out.pixels() + y * w;
      const std::uint32_t* __restrict a = input(0, at);
      const std::uint32_t* __restrict b = ranks > 1 ? input(1, at) : a;
      std::uint32_t* __restrict dst = block + at;
      const bool aligned = w % 4 == 0 && reinterpret_cast<std::uintptr_t>(dst) % 16 == 0 &&
                           reinterpret_cast<std::uintptr_t>(a) % 16 == 0 &&
                           reinterpret_cast<std::uintptr_t>(b) % 16 == 0;
      if (ranks <= 2 && streaming && aligned) {
        for (std::size_t i = 0; i < w; i += 4) {
          _mm_stream_si128(reinterpret_cast<__m128i*>(dst + i),
                           _mm_xor_si128(_mm_load_si128(reinterpret_cast<const __m128i*>(a + i)),
                                         _mm_load_si128(reinterpret_cast<const __m128i*>(b + i))));
        }
        continue;
      }
      std::uint32_t* __restrict into = ranks <= 2 ? dst : fold.data();
#pragma omp simd
      for (std::size_t i = 0; i < w; ++i) into[i] = a[i] ^ b[i];
      if (ranks <= 2) continue;
      for (int q = 2; q < ranks; ++q) {
        const std::uint32_t* __restrict e = input(q, at);
#pragma omp simd
        for (std::size_t i = 0; i < w; ++i) into[i] ^= e[i];
      }
      if (streaming && aligned) {
        for (std::size_t i = 0; i < w; i += 4) {
          _mm_stream_si128(reinterpret_cast<__m128i*>(dst + i),
                           _mm_loadu_si128(reinterpret_cast<const __m128i*>(into + i)));
        }
      } else {
        std::copy_n(into, w, dst);
      }
    }
  }
  if (streaming) _mm_sfence();
}

struct Row {
  double seconds = 0;      // per batch, max over ranks, best repetition
  std::uint64_t wire = 0;  // busiest rank's bytes per batch
};

// Times `op(stats)` `reps` times after one warm-up; collective.
template <class Op>
Row measure(const Comm& comm, int reps, Op op) {
  std::vector<double> t;
  std::uint64_t wire = 0;
  for (int r = 0; r < reps + 1; ++r) {
    CompositeStats stats;
    comm.barrier();
    const double t0 = now();
    op(stats);
    double dt = now() - t0;
    MPI_Allreduce(MPI_IN_PLACE, &dt, 1, MPI_DOUBLE, MPI_MAX, comm.handle());
    std::uint64_t busiest = std::max(stats.bytes_sent, stats.bytes_received);
    MPI_Allreduce(MPI_IN_PLACE, &busiest, 1, MPI_UINT64_T, MPI_MAX, comm.handle());
    if (r > 0) t.push_back(dt);
    wire = busiest;
  }
  return {best(t), wire};
}

// What the composite model (composite/composite_cost.hpp) sees in one of
// these collectives: every rank's sub-images hold `active` active pixels
// inside a written span of `written` (both per image), from its footprint
// band's first row if `at_band` (else from the first pixel), and the busiest
// rank's work under `network`.
cinesched::CompositeWork model_work(ImageType type, int size, int ranks,
                                    std::span<const int> owners, double active, double written,
                                    bool at_band, const CompositeOptions& options,
                                    const cinesched::NetworkModel& network) {
  const std::size_t n = owners.size();
  const std::vector<double> act(std::size_t(ranks) * n, active), wr(act.size(), written);
  std::vector<double> first(act.size(), 0.0);
  for (int p = 0; at_band && p < ranks; ++p) {
    std::fill_n(first.begin() + std::ptrdiff_t(p * n), n, double(band_first_row(size, p)) * size);
  }
  const cinesched::CompositeBatch batch{
      .ranks = ranks,
      .images = int(n),
      .pixels = std::size_t(size) * size,
      .bytes_per_pixel = 4 * (1 + cinesched::payload_planes(type)),
      .active = act,
      .owners = owners,
      .written = wr,
      .written_first = first};
  const auto work = cinesched::composite_work(batch, options);
  return cinesched::busiest_work(work, network);
}

// The rates that meet these collectives best, and how far the model is
// from them before and after: these run alone, one rank per core, where
// replay's rates are fitted to runs whose collectives share cores.
void print_fit(std::span<const cinesched::CompositeWork> work, std::span<const double> seconds,
               const cinesched::NetworkModel& preset) {
  const cinesched::NetworkModel fitted = cinesched::fit_network(work, seconds, preset);
  auto median_error = [&](const cinesched::NetworkModel& network) {
    std::vector<double> e;
    for (std::size_t s = 0; s < work.size(); ++s) {
      e.push_back(std::abs(cinesched::work_seconds(work[s], network) / seconds[s] - 1));
    }
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    return 100 * e[e.size() / 2];
  };
  std::printf(
      "model fit over %zu collectives run alone: compositing %.2f GB/s, scan %.2f Gpixel/s "
      "(shared-memory preset: %.2f, %.2f); median error %.0f %% fitted, %.0f %% preset\n",
      work.size(), fitted.composite_bytes_per_second / 1e9, fitted.scan_pixels_per_second / 1e9,
      preset.composite_bytes_per_second / 1e9, preset.scan_pixels_per_second / 1e9,
      median_error(fitted), median_error(preset));
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  {
    const Comm comm(MPI_COMM_WORLD);
    int size = 1024;
    bool quick = false;
    bool warm_heap = false;
    std::size_t cache_mib = 2048;
    std::size_t chunk_words = cinesched::CompositeContext::kDefaultChunkWords;
    std::string only;  // "static/radix-k": the dense rows of one type and algorithm
    int inputs = 1;    // distinct sub-images per rank, cycled through
    cinesched::CompositeTransport transport = cinesched::CompositeTransport::messages;
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--size" && i + 1 < argc) {
        size = std::stoi(argv[++i]);
      } else if (arg == "--quick") {
        quick = true;
      } else if (arg == "--warm-heap") {
        warm_heap = true;
      } else if (arg == "--cache-mib" && i + 1 < argc) {
        cache_mib = std::stoul(argv[++i]);
      } else if (arg == "--chunk-words" && i + 1 < argc) {
        chunk_words = std::stoul(argv[++i]);
      } else if (arg == "--inputs" && i + 1 < argc && std::stoi(argv[i + 1]) >= 1) {
        inputs = std::stoi(argv[++i]);
      } else if (arg == "--only" && i + 1 < argc) {
        only = argv[++i];
      } else if (arg == "--transport" && i + 1 < argc &&
                 (std::string(argv[i + 1]) == "messages" || std::string(argv[i + 1]) == "shared")) {
        transport = cinesched::parse_composite_transport(argv[++i]);
      } else {
        if (comm.rank() == 0) {
          std::fprintf(stderr,
                       "usage: composite_bench [--size N] [--quick] [--cache-mib M] "
                       "[--warm-heap] [--chunk-words W] [--only TYPE/ALGORITHM] "
                       "[--transport messages|shared] [--inputs K]\n");
        }
        MPI_Finalize();
        return 2;
      }
    }
    if (warm_heap) {
      mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum
      mallopt(M_TRIM_THRESHOLD, INT_MAX);
    }
    cinesched::CompositeContext context(comm, cache_mib << 20, chunk_words);
    const bool shared = transport == cinesched::CompositeTransport::shared;
    const std::vector<int> batch_sizes = {10, 40};
    // The sub-images and the largest batch's outputs, all on one rank.
    const std::size_t explorable_bytes =
        cinesched::image_bytes(ImageType::explorable, size, size) + 64;
    if (shared && !context.share_node_memory(std::size_t(batch_sizes.back() + inputs + 2) *
                                             explorable_bytes)) {
      if (comm.rank() == 0) std::fprintf(stderr, "--transport shared: the ranks span nodes\n");
      MPI_Finalize();
      return 2;
    }
    const bool root = comm.rank() == 0;
    const int ranks = comm.size();
    double copy_gbs = 0;
    if (root) copy_gbs = memcpy_gbs(std::size_t(64) << 20, 10);
    comm.barrier();
    const double mpi_gbs = ranks > 1 ? sendrecv_gbs(comm, std::size_t(16) << 20, 10) : 0.0;
    const int on_node = comm.ranks_on_node();  // collective: every rank asks
    if (root) {
      std::printf(
          "composite_bench: %d ranks (%d on this node), %dx%d images, dense sub-images, "
          "buffer cache %zu MiB, %s heap, transport %s, %d distinct sub-image(s) per rank\n",
          ranks, on_node, size, size, cache_mib, warm_heap ? "warm" : "default",
          std::string(to_string(transport)).c_str(), inputs);
      // Both conventions: the 49 and 21 GB/s count read + write
      // bytes and both directions.
      std::printf(
          "memcpy 64 MiB: %.1f GB/s copied (%.1f read+write); MPI_Sendrecv 16 MiB ranks 0<->1: "
          "%.1f GB/s one way (%.1f both ways)\n",
          copy_gbs, 2 * copy_gbs, mpi_gbs, 2 * mpi_gbs);
      std::fflush(stdout);
      std::printf("%-10s %-12s %-22s %4s %9s %9s %9s %6s %9s %8s\n", "type", "algorithm", "mode",
                  "n", "ms/image", "image GB/s", "wire GB/s", "% MPI", "model ms", "x loop");
    }
    // Every row is also a sample of the composite model run alone: what the
    // shared-memory preset predicts for it, and at the end the rates that
    // fit these collectives best (fit_network, as replay fits a trace's).
    const cinesched::NetworkModel preset = cinesched::network_preset("shared-memory");
    std::vector<cinesched::CompositeWork> samples;
    std::vector<double> sample_seconds;
    auto sample = [&](ImageType type, int n, const Row& row, std::span<const int> owners,
                      double active, double written, bool at_band,
                      const CompositeOptions& options) {
      samples.push_back(
          model_work(type, size, ranks, owners, active, written, at_band, options, preset));
      sample_seconds.push_back(row.seconds);
      return 1e3 * cinesched::work_seconds(samples.back(), preset) / n;
    };
    const double all = double(size) * size;
    for (ImageType type : {ImageType::static_color, ImageType::explorable}) {
      // The ring of sub-images consecutive images cycle through; ring
      // image j of rank r is seeded by r + ranks * j.
      std::vector<Image> ring;
      for (int j = 0; j < inputs; ++j) {
        Image dense = dense_subimage(type, size, comm.rank() + ranks * j);
        ring.push_back(shared ? *context.shared_arena()->try_copy(dense) : std::move(dense));
      }
      const Image& local = ring.front();
      std::size_t next_input = 0;  // the ring image the next composite reads
      auto input = [&]() -> const Image& { return ring[next_input++ % ring.size()]; };
      auto new_output = [&]() {
        return shared ? *context.shared_arena()->try_take(type, size, size)
                      : Image::for_overwrite(type, size, size);
      };
      // The bytes every composite below must at least read and write, per
      // image, moved by a plain loop (no compositor is asked;
      // stream_image()) into the largest batch's number of distinct
      // outputs as a batch writes them, each output written once before
      // (mapped, as the composites' are).
      double limit_ms = 0;
      const bool want_limit =
          only.empty() || only.rfind(std::string(to_string(type)) + "/", 0) == 0;
      if (want_limit) {
        std::vector<Image> outs;
        for (int i = 0; i < batch_sizes.back(); ++i) outs.push_back(new_output());
        double per_image[2] = {0, 0};
        for (const bool streaming : {false, true}) {
          const Row row = measure(comm, quick ? 1 : 3, [&](CompositeStats&) {
            for (Image& out : outs) {
              stream_image(ring, next_input, out, ranks, comm.rank(), streaming);
              next_input += std::size_t(ranks);
            }
          });
          per_image[streaming] = 1e3 * row.seconds / double(outs.size());
        }
        limit_ms = std::min(per_image[0], per_image[1]);
        if (root) {
          const double bytes = double(ranks + 1) * double(local.bytes());
          for (const bool streaming : {false, true}) {
            std::printf("%-10s %-12s %-22s %4d %9.3f %9.2f %9s %6s %9s %8.2f   (%.1f GB/s moved)\n",
                        std::string(to_string(type)).c_str(), "-",
                        streaming ? "same bytes: loop, stream" : "same bytes: loop, cached",
                        batch_sizes.back(), per_image[streaming],
                        double(local.bytes()) / per_image[streaming] / 1e6, "", "", "",
                        per_image[streaming] / limit_ms, bytes / per_image[streaming] / 1e6);
          }
          std::fflush(stdout);
        }
      }
      for (const auto& entry : cinesched::compositors()) {
        if (!only.empty() && only != std::string(to_string(type)) + "/" + std::string(entry.name)) {
          continue;
        }
        CompositeOptions options;
        options.algorithm = entry.kind;
        options.transport = transport;
        double ci_model_ms = 0;  // C(i)'s, for the rows of n C(i)
        // `fitted`: the row is one collective the model describes (n C(i)
        // in a row are n of them; their model ms is C(i)'s).
        auto report = [&](const char* mode, std::span<const int> owners, const Row& row,
                          bool fitted = true) {
          const int n = int(owners.size());
          const double model_ms =
              fitted ? sample(type, n, row, owners, all, all, false, options) : ci_model_ms;
          if (fitted && n == 1) ci_model_ms = model_ms;
          if (!root) return;
          const double image_gbs = double(n) * double(local.bytes()) / row.seconds / 1e9;
          const double wire_gbs = double(row.wire) / row.seconds / 1e9;
          const double ms = 1e3 * row.seconds / n;
          std::printf("%-10s %-12s %-22s %4d %9.3f %9.2f %9.2f %6.0f %9.3f %8.2f\n",
                      std::string(to_string(type)).c_str(), std::string(entry.name).c_str(), mode,
                      n, ms, image_gbs, wire_gbs, mpi_gbs > 0 ? 100.0 * wire_gbs / mpi_gbs : 0.0,
                      model_ms, limit_ms > 0 ? ms / limit_ms : 0.0);
          std::fflush(stdout);
        };
        const int on_root[] = {0};
        // One output, taken back and handed out again by every call (as a
        // pool recycles it); its lines stay in the cache between calls.
        report("C(i): to root", on_root, measure(comm, quick ? 3 : 10, [&](CompositeStats& stats) {
                 cinesched::composite_image(context, input(), 0, options, stats);
               }));
        for (int n : batch_sizes) {
          // The batch's sub-images, the ring's in turn.
          std::vector<const Image*> locals{std::size_t(n), nullptr};
          auto next_batch = [&]() -> std::span<const Image* const> {
            for (const Image*& image : locals) image = &input();
            return locals;
          };
          const int reps = quick ? 1 : (n > 10 ? 3 : 5);
          // n C(i) in a row with every output kept, as a batch keeps its n.
          const std::vector<int> one_each(std::size_t(n), 0);
          report(
              "C(i) x n, outputs kept", one_each, measure(comm, reps, [&](CompositeStats& stats) {
                std::vector<std::optional<Image>> kept;
                for (int i = 0; i < n; ++i) {
                  kept.push_back(cinesched::composite_image(context, input(), 0, options, stats));
                }
              }));
          const std::vector<int> owners = cinesched::default_owners(n, ranks);
          report("MC no gather (A4)", owners, measure(comm, reps, [&](CompositeStats& stats) {
                   cinesched::multi_composite(context, next_batch(), owners, options, stats);
                 }));
          const std::vector<int> to_root(std::size_t(n), 0);
          report("MC to rank 0 (A3)", to_root, measure(comm, reps, [&](CompositeStats& stats) {
                   cinesched::multi_composite(context, next_batch(), to_root, options, stats);
                 }));
        }
      }
    }
    // What reading only the written span saves: the same footprints, the
    // compositor told where they are or not (radix-k, one image to root).
    if (shared) only = "-";  // the rows below are about the message path's reads
    if (root && only.empty()) std::printf("footprints: 1/8 of the rows active per rank\n");
    for (ImageType type : {ImageType::static_color, ImageType::explorable}) {
      if (!only.empty()) break;
      for (bool whole : {true, false}) {
        const Image local = footprint_subimage(type, size, comm.rank(), whole);
        CompositeOptions options;
        options.algorithm = cinesched::CompositorKind::radix_k;
        const Row row = measure(comm, quick ? 3 : 10, [&](CompositeStats& stats) {
          cinesched::composite_image(context, local, 0, options, stats);
        });
        const int on_root[] = {0};
        const double band = all / 8;
        const double model_ms =
            sample(type, 1, row, on_root, band, whole ? all : band, !whole, options);
        if (root) {
          std::printf("%-10s %-12s %-22s %4d %9.3f %9s %9s %6s %9.3f\n",
                      std::string(to_string(type)).c_str(), "radix-k",
                      whole ? "C(i), written: all" : "C(i), written: band", 1, 1e3 * row.seconds,
                      "", "", "", model_ms);
          std::fflush(stdout);
        }
      }
    }
    // What reading only the drawn bands saves over the rows they span.
    if (root && only.empty()) std::printf("silhouettes: a disc of radius size/4 per rank\n");
    for (ImageType type : {ImageType::static_color, ImageType::explorable}) {
      if (!only.empty()) break;
      for (bool bands : {false, true}) {
        const Image local = disc_subimage(type, size, comm.rank(), bands);
        CompositeOptions options;
        options.algorithm = cinesched::CompositorKind::radix_k;
        const Row row = measure(comm, quick ? 3 : 10, [&](CompositeStats& stats) {
          cinesched::composite_image(context, local, 0, options, stats);
        });
        if (root) {
          std::printf("%-10s %-12s %-22s %4d %9.3f\n", std::string(to_string(type)).c_str(),
                      "radix-k", bands ? "C(i), read: bands" : "C(i), read: rows", 1,
                      1e3 * row.seconds);
          std::fflush(stdout);
        }
      }
    }
    if (root) print_fit(samples, sample_seconds, preset);
  }
  MPI_Finalize();
  return 0;
}
