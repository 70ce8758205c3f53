#include "composite/composite_cost.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "composite/registry.hpp"

namespace cinesched {
namespace {

struct Preset {
  std::string_view name;
  NetworkModel model;
};

// shared-memory: Open MPI's vader between the ranks of this 2-core node:
// MPI_Sendrecv 9.4 GB/s one way and dense compositing at 3.4 GB/s of image
// bytes per rank (bench/composite_bench, 2026-12-12), and a scan of the
// held range at 0.3 Gpixel/s (the median of the rates fitted to 18 quiet
// traces of traditional, bench/replay_validation.sh, 2026-12-21), whose
// collectives share a core with renders and writes; replay fits both rates
// to the run.
//
// The machines we do not have run a rank per core, so their rates start
// from this machine's collectives run alone: 9.2 GB/s compositing and 2.95
// Gpixel/s scanning (the rates fitted to bench/composite_bench's 34
// collectives, median of 3 steady runs, 2026-12-22), halved for a core of
// 2012 whose node's memory is shared by 16 ranks. cab: the paper's machines
// (phase 1 ran on LLNL's Surface, phase 2 on Cab: 16 Xeon E5-2670 cores per
// node), with InfiniBand QDR, which the paper does not state: ~3.2 GB/s and
// ~1.5 us per node. gemini: a Titan-class Cray XK7, a Gemini NIC of ~5.8
// GB/s shared by the node's 16 cores, ~1.5 us MPI latency. Assumptions,
// stated in docs/PERFORMANCE.md with what the study gives under others.
constexpr double kAloneComposite = 9.2e9 / 2, kAloneScan = 2.95e9 / 2;
// const, not constexpr: a constexpr std::string member is beyond clang 14
// with GCC 12's library (the fuzz build, tools/fuzz.sh).
const Preset kPresets[] = {
    {"shared-memory", {"shared-memory", 2e-6, 0.5e-6, 9.4e9, 3.4e9, 0.3e9}},
    {"gemini", {"gemini", 1.5e-6, 1e-6, 5.8e9 / 16, kAloneComposite, kAloneScan, 5.8e9}},
    {"cab", {"cab", 1.5e-6, 1e-6, 3.2e9 / 16, kAloneComposite, kAloneScan, 3.2e9}},
};

// NetworkModel's rates, as a network file names them (all required).
constexpr const char* kNetworkRates[] = {"latency_seconds",
                                         "message_seconds",
                                         "bandwidth_bytes_per_second",
                                         "composite_bytes_per_second",
                                         "scan_pixels_per_second",
                                         "node_bandwidth_bytes_per_second"};

double positive_field(const nlohmann::json& j, const char* key) {
  if (!j.contains(key))
    throw std::invalid_argument(std::string("network: missing '") + key +
                                "' (a network file states every rate: " + network_fields() + ")");
  const auto& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() <= 0) {
    throw std::invalid_argument(std::string("network: '") + key + "' must be a number > 0");
  }
  return v.get<double>();
}

// Where along the batch's long range a rank's active pixels lie: pieces of
// even density, sorted and apart. A rank's own sub-image spreads its active
// pixels evenly over its written span (or the whole image if the span's
// place is unknown); a composited part holds the sum of its members' pixels,
// up to every pixel, which is exact for footprints that do not overlap and
// an upper bound otherwise.
class ActiveProfile {
 public:
  // Pieces must come in order and not overlap.
  void add(double begin, double end, double density) {
    if (end > begin && density > 0) pieces_.push_back({begin, end, density});
  }

  double active_in(double a, double b) const {
    double sum = 0;
    for (const Piece& p : pieces_) {
      const double lo = std::max(a, p.begin), hi = std::min(b, p.end);
      if (hi > lo) sum += (hi - lo) * p.density;
    }
    return sum;
  }

  double total() const {
    double sum = 0;
    for (const Piece& p : pieces_) sum += (p.end - p.begin) * p.density;
    return sum;
  }

  /// What `members` hold of [a, b), composited into one.
  static ActiveProfile composite(std::span<const ActiveProfile* const> members, double a,
                                 double b) {
    std::vector<Touch> touching;
    for (std::size_t i = 0; i < members.size(); ++i) {
      for (const Piece& p : members[i]->pieces_) {
        if (p.begin < b && p.end > a) touching.push_back({int(i), p});
      }
    }
    return composite_of(touching, a, b);
  }

  /// One round of a group's exchange: `members` hold [lo, hi), cut into
  /// members.size() parts (SwapSchedule::part), and member j keeps part j.
  /// Adds to bytes_in[j] bytes_per_pixel times the active pixels every other
  /// member holds in part j (what active_in says), in member order; sets
  /// kept[j] to member j's own; returns part j composited (what
  /// composite(members, a_j, z_j) says) at j. The same figures, with the
  /// same additions in the same order, as asking every member of every part,
  /// but a part visits only the pieces that overlap it: a direct send at
  /// 4096 ranks would visit 4096 members' every piece 4096 times.
  static std::vector<ActiveProfile> exchange(std::span<const ActiveProfile* const> members,
                                             std::size_t lo, std::size_t hi, double bytes_per_pixel,
                                             std::span<double> bytes_in, std::span<double> kept) {
    const int k = int(members.size());
    std::vector<double> starts(std::size_t(k) + 1);  // part j: [starts[j], starts[j + 1])
    for (int j = 0; j < k; ++j) starts[j] = double(SwapSchedule::part(lo, hi, j, k).first);
    starts[k] = double(hi);
    std::vector<ActiveProfile> parts(static_cast<std::size_t>(k));
    // A block of parts at a time: each member's pieces are walked once per
    // block, and what touches the block's parts stays small.
    constexpr int kBlock = 64;
    std::vector<std::vector<Touch>> touching(kBlock);
    std::vector<std::size_t> cursor(static_cast<std::size_t>(k), 0);  // first piece not passed
    for (int j0 = 0; j0 < k; j0 += kBlock) {
      const int j1 = std::min(k, j0 + kBlock);
      const double b0 = starts[j0], b1 = starts[j1];
      if (!(b1 > b0)) continue;
      for (auto& t : touching) t.clear();
      for (int i = 0; i < k; ++i) {
        const std::vector<Piece>& pieces = members[i]->pieces_;
        std::size_t& c = cursor[i];
        while (c < pieces.size() && pieces[c].end <= b0) ++c;
        for (std::size_t q = c; q < pieces.size() && pieces[q].begin < b1; ++q) {
          const Piece& p = pieces[q];
          // The first part that ends past the piece's start, then those it reaches.
          int j = int(std::upper_bound(starts.begin() + j0 + 1, starts.begin() + j1 + 1, p.begin) -
                      starts.begin()) -
                  1;
          for (; j < j1 && starts[j] < p.end; ++j) {
            if (starts[j + 1] > starts[j]) touching[j - j0].push_back({i, p});
          }
        }
      }
      for (int j = j0; j < j1; ++j) {
        const double a = starts[j], z = starts[j + 1];
        const std::vector<Touch>& list = touching[j - j0];
        double in = bytes_in[j];
        for (std::size_t t = 0; t < list.size();) {
          const int i = list[t].member;
          double sum = 0;
          for (; t < list.size() && list[t].member == i; ++t) {
            const Piece& p = list[t].piece;
            const double from = std::max(a, p.begin), to = std::min(z, p.end);
            if (to > from) sum += (to - from) * p.density;
          }
          if (i == j) {
            kept[j] = sum;
          } else {
            in += sum * bytes_per_pixel;
          }
        }
        bytes_in[j] = in;
        parts[j] = composite_of(list, a, z);
      }
    }
    return parts;
  }

 private:
  struct Piece {
    double begin, end, density;
  };
  // A piece of a member that overlaps the range asked about (a copy: a
  // part's pieces are read together, and lie apart in their members).
  struct Touch {
    int member;
    Piece piece;
  };

  // [a, b) composited from the pieces that overlap it, in member order and
  // each member's in order: every cut is a piece's end, and a cut's density
  // is the sum of its members', up to every pixel.
  static ActiveProfile composite_of(std::span<const Touch> touching, double a, double b) {
    std::vector<double> cuts{a, b};
    for (const Touch& t : touching) {
      if (t.piece.begin > a && t.piece.begin < b) cuts.push_back(t.piece.begin);
      if (t.piece.end > a && t.piece.end < b) cuts.push_back(t.piece.end);
    }
    std::sort(cuts.begin(), cuts.end());
    cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
    std::vector<double> density(cuts.size() - 1, 0.0);
    if (density.size() == 1) {  // no piece ends inside: the common case of many ranks
      double sum = 0;
      for (const Touch& t : touching) sum += t.piece.density;
      density[0] = sum;
      touching = {};
    }
    std::size_t c = 0;
    for (std::size_t t = 0; t < touching.size(); ++t) {
      if (t == 0 || touching[t].member != touching[t - 1].member) c = 0;
      const Piece& p = touching[t].piece;
      while (c + 1 < cuts.size() && cuts[c + 1] <= p.begin) ++c;
      for (std::size_t d = c; d + 1 < cuts.size() && cuts[d] < p.end; ++d) {
        if (cuts[d + 1] > p.begin) density[d] += p.density;
      }
    }
    ActiveProfile out;
    for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
      const double d = std::min(1.0, density[c]);
      if (d <= 0) continue;
      if (!out.pieces_.empty() && out.pieces_.back().end == cuts[c] &&
          out.pieces_.back().density == d) {
        out.pieces_.back().end = cuts[c + 1];
      } else {
        out.add(cuts[c], cuts[c + 1], d);
      }
    }
    return out;
  }

  std::vector<Piece> pieces_;
};

}  // namespace

NetworkModel network_preset(std::string_view name) {
  for (const Preset& p : kPresets) {
    if (p.name == name) return p.model;
  }
  throw std::invalid_argument("unknown network '" + std::string(name) +
                              "'; allowed: " + network_preset_names() + " or a JSON file");
}

std::string network_preset_names() {
  std::string names;
  for (const Preset& p : kPresets) names += (names.empty() ? "" : ", ") + std::string(p.name);
  return names;
}

std::string network_fields() {
  std::string list = "name";
  for (const char* k : kNetworkRates) list += ", " + std::string(k);
  return list;
}

NetworkModel network_from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("network: expected a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "name" && std::find(std::begin(kNetworkRates), std::end(kNetworkRates), key) ==
                             std::end(kNetworkRates)) {
      throw std::invalid_argument("network: unknown key '" + key +
                                  "' (allowed: " + network_fields() + ")");
    }
  }
  NetworkModel n;
  n.name = "custom";
  // Checked, not j.value(): that throws nlohmann's type_error for a name of
  // another type, past the std::invalid_argument promised.
  if (j.contains("name")) {
    if (!j["name"].is_string()) throw std::invalid_argument("network: 'name' must be a string");
    n.name = j["name"].get<std::string>();
  }
  // Every rate stated: none comes silently from this machine's preset.
  n.latency_seconds = positive_field(j, "latency_seconds");
  n.message_seconds = positive_field(j, "message_seconds");
  n.bandwidth_bytes_per_second = positive_field(j, "bandwidth_bytes_per_second");
  n.composite_bytes_per_second = positive_field(j, "composite_bytes_per_second");
  n.scan_pixels_per_second = positive_field(j, "scan_pixels_per_second");
  n.node_bandwidth_bytes_per_second = positive_field(j, "node_bandwidth_bytes_per_second");
  return n;
}

namespace {

// The in-place path (composite/shared_composite.hpp): the batch's images in
// batch order as one long run of rows, which the ranks claim in short runs
// as they come free. Wherever a row lies its rank reads every rank's drawn
// bands there and writes the output where any was drawn: pixels at the scan
// rate, no bytes, no messages; one allgather of placements and one barrier,
// two rounds. The work is summed over the run cut into equal parts, and
// every rank does an equal share of the sum, as the claims make it (a rank
// slowed by something else claims less, which no model of its costs sees).
// A sub-image's drawn pixels lie evenly over its written span (the whole
// image if the span's place is unknown); the output's written pixels are at
// most the hull of the spans and at most what was read.
std::vector<CompositeWork> shared_composite_work(const CompositeBatch& b) {
  const int P = b.ranks;
  std::vector<CompositeWork> work(static_cast<std::size_t>(P));
  const double pixels = double(b.pixels);
  const double total = pixels * b.images;
  const std::span<const double> read = b.drawn.empty() ? b.written : b.drawn;
  auto at = [&](int q, int k) { return std::size_t(q) * b.images + k; };
  for (int me = 0; me < P; ++me) {
    const double lo = total * me / P, hi = total * (me + 1) / P;
    CompositeWork& w = work[me];
    w.rounds = 2;
    const int k0 = int(lo / pixels);
    for (int k = k0; k < b.images && k * pixels < hi; ++k) {
      const double a = std::max(lo, k * pixels) - k * pixels;
      const double z = std::min(hi, (k + 1) * pixels) - k * pixels;
      double hull_lo = pixels, hull_hi = 0, sum = 0;
      for (int q = 0; q < P; ++q) {
        double first = 0, length = pixels;
        if (!b.written_first.empty() && !b.written.empty()) {
          first = std::min(b.written_first[at(q, k)], pixels);
          length = std::min(b.written[at(q, k)], pixels - first);
        }
        if (length <= 0) continue;
        const double drawn = read.empty() ? length : std::min(read[at(q, k)], length);
        const double overlap = std::max(0.0, std::min(z, first + length) - std::max(a, first));
        sum += drawn * overlap / length;
        if (drawn > 0)
          hull_lo = std::min(hull_lo, first), hull_hi = std::max(hull_hi, first + length);
      }
      const double hull = std::max(0.0, std::min(z, hull_hi) - std::max(a, hull_lo));
      w.pixels += sum + std::min(hull, sum);
    }
  }
  double all = 0;
  for (const CompositeWork& w : work) all += w.pixels;
  for (CompositeWork& w : work) w.pixels = all / P;
  return work;
}

}  // namespace

std::vector<CompositeWork> composite_work(const CompositeBatch& b,
                                          const CompositeOptions& options) {
  const int P = b.ranks;
  if (P < 1 || b.images < 1 || b.active.size() != std::size_t(P) * b.images ||
      b.owners.size() != std::size_t(b.images) ||
      (!b.written.empty() && b.written.size() != b.active.size()) ||
      (!b.written_first.empty() && b.written_first.size() != b.written.size()) ||
      (!b.drawn.empty() && b.drawn.size() != b.active.size())) {
    throw std::invalid_argument(
        "composite_work: active, written or owners do not match ranks and images");
  }
  if (P == 1) return std::vector<CompositeWork>(1);
  if (options.transport == CompositeTransport::shared) return shared_composite_work(b);
  std::vector<CompositeWork> work(static_cast<std::size_t>(P));
  const SwapSchedule s = compositor(options.algorithm).schedule(P, options);
  const std::size_t pixels = b.pixels;
  const double range = double(pixels) * b.images;
  const double bpp = b.bytes_per_pixel;
  auto at = [&](int p, int k) { return std::size_t(p) * b.images + k; };
  // The images in range order, as the engine lays them out: by their
  // owner's final slot, so that owners hold their own images at the end.
  std::vector<int> slot_of_rank(static_cast<std::size_t>(P), s.members());
  for (int m = 0; m < s.members(); ++m) slot_of_rank[s.rank_of(m)] = s.slot(m);
  std::vector<int> order(static_cast<std::size_t>(b.images));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
    return slot_of_rank[b.owners[x]] < slot_of_rank[b.owners[y]];
  });
  std::vector<ActiveProfile> held(static_cast<std::size_t>(P));
  for (int p = 0; p < P; ++p) {
    double start = 0;
    for (int k : order) {
      const double a = b.active[at(p, k)];
      double first = 0, length = double(pixels);
      if (!b.written_first.empty() && b.written[at(p, k)] > 0) {
        first = std::min(b.written_first[at(p, k)], double(pixels));
        length = std::min(b.written[at(p, k)], double(pixels) - first);
      }
      if (length > 0) held[p].add(start + first, start + first + length, std::min(1.0, a / length));
      start += double(pixels);
    }
  }
  // Pixels of its own sub-images a rank reads: their drawn bands (the rest
  // is known background), else their written spans, else all of them.
  std::vector<double> own(static_cast<std::size_t>(P), range);
  const std::span<const double> read = b.drawn.empty() ? b.written : b.drawn;
  if (!read.empty()) {
    for (int p = 0; p < P; ++p) {
      own[p] = 0;
      for (int k = 0; k < b.images; ++k) own[p] += std::min(read[at(p, k)], double(pixels));
    }
  }
  std::vector<bool> holds_own(static_cast<std::size_t>(P), true);  // not yet a strip
  bool folding = false;
  for (int p = 0; p < P; ++p) {
    const int into = s.folds_into(p);
    if (into < 0) continue;
    const double bytes = held[p].total() * bpp;
    work[p].messages += 1;
    work[p].bytes_out += bytes;
    work[p].pixels += own[p];
    holds_own[into] = false;
    work[into].messages += 1;
    work[into].bytes_in += bytes;
    work[into].pixels += range;
    folding = true;
    const ActiveProfile* both[] = {&held[into], &held[p]};
    held[into] = ActiveProfile::composite(both, 0, range);
  }
  double rounds = s.rounds() + (folding ? 1 : 0);
  // Every member holds the same part of the range as the rest of its group.
  std::vector<std::pair<std::size_t, std::size_t>> holds(static_cast<std::size_t>(P),
                                                         {0, pixels * std::size_t(b.images)});
  for (int r = 0; r < s.rounds(); ++r) {
    const int k = s.k(r);
    std::vector<ActiveProfile> next(held.size());
    std::vector<const ActiveProfile*> group(static_cast<std::size_t>(k));
    std::vector<int> keeper(static_cast<std::size_t>(k));   // the rank that keeps part j
    std::vector<double> kept(static_cast<std::size_t>(k));  // its active pixels there
    std::vector<double> bytes_in(static_cast<std::size_t>(k));
    for (int m = 0; m < s.members(); ++m) {
      if (s.digit(m, r) != 0) continue;  // once per group
      const auto [lo, hi] = holds[s.rank_of(m)];
      const double size = double(hi - lo);
      for (int j = 0; j < k; ++j) {
        keeper[j] = s.rank_of(s.partner(m, r, j));
        group[j] = &held[keeper[j]];
      }
      std::fill(kept.begin(), kept.end(), 0.0);
      for (int j = 0; j < k; ++j) bytes_in[j] = work[keeper[j]].bytes_in;
      std::vector<ActiveProfile> parts =
          ActiveProfile::exchange(group, lo, hi, bpp, bytes_in, kept);
      for (int j = 0; j < k; ++j) {
        const int p = keeper[j];
        CompositeWork& w = work[p];
        w.bytes_in = bytes_in[j];
        w.messages += 2 * (k - 1);
        w.bytes_out += (held[p].total() - kept[j]) * bpp;
        // The parts it sends are scanned where they may hold active pixels
        // (its own sub-images' drawn bands, a strip's marks: about its active
        // pixels), and the part it keeps is written whole.
        const double sent = holds_own[p] ? own[p] * (k - 1) / k : held[p].total() - kept[j];
        w.pixels += sent + size / k;
        holds_own[p] = false;
        next[p] = std::move(parts[j]);
        holds[p] = SwapSchedule::part(lo, hi, j, k);
      }
    }
    held = std::move(next);
  }
  // Final parts: what a member holds of images it does not own goes to
  // their owners, one message per owner, with the pixels that lie there.
  // An owner decodes them onto its background, as a gather's root does.
  bool final_sends = false;
  std::vector<int> last_sender(static_cast<std::size_t>(P), -1);
  std::vector<double> final_in(static_cast<std::size_t>(P), 0.0);
  for (int m = 0; m < s.members(); ++m) {
    const int q = s.rank_of(m);
    const auto [lo, hi] = holds[q];
    int last_owner = -1;
    for (std::size_t t = lo / pixels; t < order.size() && t * pixels < hi; ++t) {
      const int o = b.owners[order[t]];
      if (o == q) continue;
      const double a = double(std::max(lo, t * pixels)), z = double(std::min(hi, (t + 1) * pixels));
      const double bytes = held[q].active_in(a, z) * bpp;
      final_sends = true;
      work[q].bytes_out += bytes;
      work[q].copied_bytes += bytes;
      work[q].pixels += held[q].active_in(a, z);  // a strip: scanned where marked
      work[o].bytes_in += bytes;
      work[o].copied_bytes += bytes;
      work[o].pixels += z - a;
      final_in[o] += bytes;
      if (o != last_owner) work[q].messages += 1;
      if (last_sender[o] != q) work[o].messages += 1;
      last_owner = o;
      last_sender[o] = q;
    }
  }
  // With one owner receiving, it receives its final parts as a gather's root
  // does: alone on its node.
  int receivers = 0, receiver = -1;
  for (int p = 0; p < P; ++p) {
    if (last_sender[p] >= 0) ++receivers, receiver = p;
  }
  if (receivers == 1) work[receiver].bytes_in_alone = final_in[receiver];
  if (final_sends) rounds += 1;
  for (CompositeWork& w : work) w.rounds = rounds;
  return work;
}

std::vector<CompositeWork> gather_work(const CompositeBatch& b, int root,
                                       CompositeTransport transport) {
  if (b.active.size() != std::size_t(b.ranks) * b.images ||
      b.owners.size() != std::size_t(b.images) || root < 0 || root >= b.ranks) {
    throw std::invalid_argument("gather_work: active, owners or root do not match the ranks");
  }
  std::vector<CompositeWork> work(static_cast<std::size_t>(b.ranks));
  if (transport == CompositeTransport::shared) {
    // In place (shared_gather): root copies every image of the batch whole
    // from its owner's segment, its own too, at the node's memory bandwidth
    // (a copy, not a composite: no scan); one allgather, one barrier.
    if (b.ranks == 1) return work;
    for (CompositeWork& w : work) w.rounds = 2;
    const double bytes = double(b.pixels) * b.images * b.bytes_per_pixel;
    work[root].bytes_in = work[root].copied_bytes = work[root].bytes_in_alone = bytes;
    return work;
  }
  for (int k = 0; k < b.images; ++k) {
    const int owner = b.owners[k];
    if (owner == root) continue;
    double a = 0;
    for (int q = 0; q < b.ranks; ++q) a += b.active[std::size_t(q) * b.images + k];
    const double bytes = std::min(a, double(b.pixels)) * b.bytes_per_pixel;
    work[owner].messages += 1;
    work[owner].bytes_out += bytes;
    work[owner].pixels += double(b.pixels);
    work[root].messages += 1;
    work[root].bytes_in += bytes;
    work[root].pixels += double(b.pixels);  // its new image, cleared to background
  }
  const bool moves = std::any_of(work.begin(), work.end(), [](auto& w) { return w.messages > 0; });
  for (CompositeWork& w : work) {
    w.rounds = moves ? 1 : 0;
    w.copied_bytes = w.bytes_out + w.bytes_in;
  }
  // The root receives while the other ranks of its node wait for it.
  work[root].bytes_in_alone = work[root].bytes_in;
  return work;
}

namespace {

// Rounds, messages and bytes on the wire: what the rates do not cover.
double transfer_seconds(const CompositeWork& w, const NetworkModel& n) {
  const double node = n.node_bandwidth_bytes_per_second > 0 ? n.node_bandwidth_bytes_per_second
                                                            : n.bandwidth_bytes_per_second;
  return w.rounds * n.latency_seconds + w.messages * n.message_seconds +
         std::max(w.bytes_out, w.bytes_in - w.bytes_in_alone) / n.bandwidth_bytes_per_second +
         w.bytes_in_alone / node;
}

// Bytes encoded, blended and decoded; a copy (gather, final part) is in the scan.
double blended_bytes(const CompositeWork& w) {
  return std::max(0.0, w.bytes_out + w.bytes_in - w.copied_bytes);
}

}  // namespace

double work_seconds(const CompositeWork& w, const NetworkModel& n) {
  return transfer_seconds(w, n) + blended_bytes(w) / n.composite_bytes_per_second +
         w.pixels / n.scan_pixels_per_second;
}

double collective_seconds(std::span<const CompositeWork> work, const NetworkModel& network) {
  double worst = 0;
  for (const CompositeWork& w : work) worst = std::max(worst, work_seconds(w, network));
  return worst;
}

const CompositeWork& busiest_work(std::span<const CompositeWork> work,
                                  const NetworkModel& network) {
  return *std::max_element(work.begin(), work.end(), [&](const auto& a, const auto& b) {
    return work_seconds(a, network) < work_seconds(b, network);
  });
}

NetworkModel fit_network(std::span<const CompositeWork> work, std::span<const double> seconds,
                         NetworkModel network) {
  // y = what the rates must explain: the time after latency, messages and
  // transfer; least squares for y = bytes * kb + pixels * kp.
  double bb = 0, bp = 0, pp = 0, by = 0, py = 0, total_y = 0, total_model = 0, rounds = 0,
         left_for_latency = 0;
  const double kb0 = 1 / network.composite_bytes_per_second;
  const double kp0 = 1 / network.scan_pixels_per_second;
  const std::size_t n = std::min(work.size(), seconds.size());
  for (std::size_t s = 0; s < n; ++s) {
    const CompositeWork& w = work[s];
    const double b = blended_bytes(w), px = w.pixels;
    const double y = seconds[s] - transfer_seconds(w, network);
    bb += b * b, bp += b * px, pp += px * px, by += b * y, py += px * y;
    total_y += y;
    total_model += b * kb0 + px * kp0;
    rounds += w.rounds;
    left_for_latency += std::max(0.0, y + w.rounds * network.latency_seconds - b * kb0 - px * kp0);
  }
  const double det = bb * pp - bp * bp;
  if (n > 2 && det > 1e-9 * bb * pp) {
    const double kb = (by * pp - bp * py) / det;
    const double kp = (bb * py - bp * by) / det;
    if (kb > 0 && kp > 0) {
      network.composite_bytes_per_second = 1 / kb;
      network.scan_pixels_per_second = 1 / kp;
      return network;
    }
  }
  if (total_model > 0 && total_y > 0) {
    const double scale = total_y / total_model;
    // Samples that blend no byte (in-place composites) say nothing of the
    // compositing rate.
    if (bb > 0) network.composite_bytes_per_second /= scale;
    network.scan_pixels_per_second /= scale;
  } else if (rounds > 0) {
    // Nothing scanned, or the latency alone exceeds what was measured: the
    // rounds' own time is what is left after the rest.
    network.latency_seconds = std::max(left_for_latency / rounds, 1e-9);
  }
  return network;
}

}  // namespace cinesched
