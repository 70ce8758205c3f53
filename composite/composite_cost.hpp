#pragma once
/// @brief What a composite costs: the schedule's rounds and the active pixels they move.
///
/// A model, not a measurement, for replaying plans on machines we do not
/// have. On the message path, per rank, over the rounds of the same SwapSchedule the compositor
/// runs (direct send, binary swap with folding, radix-k), then the sends of
/// final parts to the images' owners:
///   seconds = rounds * latency + messages * per-message overhead
///           + max(bytes out, bytes in) / bandwidth + bytes composited / compositing rate
///           + pixels scanned / scan rate
/// where a rank writes every pixel of the part it keeps in a round and scans
/// of the parts it sends only where active pixels may lie: its own
/// sub-images' drawn bands, and of a part it composited (a strip) what
/// arrived or was drawn there, about its active pixels.
/// Final parts and gathers are copies onto background: scanned where active
/// on the sender, written whole on the receiver, not composited.
/// A round's messages travel together, so latency is paid per round,
/// and a collective lasts as long as its busiest rank. Only active pixels
/// travel, from where they lie: a sub-image's spread evenly over its written
/// span, and a part that k ranks composited holding the sum of theirs (up to
/// every pixel), which is exact for footprints that do not overlap and an
/// upper bound otherwise. So one image's pixels can pile onto the few ranks
/// whose parts its footprints cover, where a batch of many spreads them.
///
/// Example:
///   CompositeBatch batch{.ranks = 4, .images = 1, .pixels = 512 * 512, .bytes_per_pixel = 8,
///                        .active = active, .owners = owners};
///   double s = collective_seconds(composite_work(batch, {}), network_preset("cab"));
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "composite/compositor.hpp"

namespace cinesched {

struct NetworkModel {
  std::string name;
  double latency_seconds = 2e-6;            // per round: a rendezvous of its ranks
  double message_seconds = 1e-6;            // per message sent or received
  double bandwidth_bytes_per_second = 9e9;  // per rank, one way
  double composite_bytes_per_second = 2e9;  // encode, blend and decode, per rank
  double scan_pixels_per_second = 1e9;      // pixels of a held range scanned or copied, per rank
  /// One rank's bandwidth when no other rank of its node moves data (0 =
  /// bandwidth_bytes_per_second).
  double node_bandwidth_bytes_per_second = 0;
};

/// "shared-memory" (one node like this one), "gemini" (a Titan-class Cray
/// XK7, one rank per core) or "cab" (the paper's LLNL clusters, one rank per
/// core); docs/PERFORMANCE.md gives the figures' sources. Throws
/// std::invalid_argument naming the allowed names.
NetworkModel network_preset(std::string_view name);
/// The preset for machines we do not have: synth-trace files and the
/// study's simulated cells.
inline constexpr std::string_view kPaperMachineNetwork = "cab";
std::string network_preset_names();
/// {"latency_seconds", "message_seconds", "bandwidth_bytes_per_second",
///  "composite_bytes_per_second", "scan_pixels_per_second",
///  "node_bandwidth_bytes_per_second"}, every one required, > 0 and finite,
/// and "name" (optional). Any other key is refused, naming it: a user's
/// machine never inherits a rate fitted on ours. Throws
/// std::invalid_argument naming the field.
NetworkModel network_from_json(const nlohmann::json& j);
/// The keys network_from_json reads: "name, latency_seconds, ..." (for help texts).
std::string network_fields();

/// One composite collective as the model sees it.
struct CompositeBatch {
  int ranks = 1;
  int images = 1;
  std::size_t pixels = 0;          // per image
  int bytes_per_pixel = 8;         // on the wire, per active pixel
  std::span<const double> active;  // [p * images + k]: active pixels of image k on rank p
  std::span<const int> owners;     // the rank each image ends on
  /// [p * images + k]: pixels of image k's written span on rank p, which is
  /// all its first round scans of it (empty: every pixel).
  std::span<const double> written;
  /// [p * images + k]: the index of that span's first pixel, where its active
  /// pixels lie (empty: unknown, spread over the whole image).
  std::span<const double> written_first;
  /// [p * images + k]: pixels of image k's drawn bands on rank p
  /// (Image::drawn()), which is all its first round reads of it, the rest
  /// of the span being known background (empty: the written span's).
  std::span<const double> drawn;
};

/// What one rank does in a collective.
struct CompositeWork {
  double rounds = 0;
  double messages = 0;
  double bytes_out = 0;
  double bytes_in = 0;
  double pixels = 0;  // scanned or copied, active or not
  /// The part of bytes_out + bytes_in copied, not composited: a gather's
  /// images and a composite's final parts, decoded onto background. Their
  /// cost is in the scan, not the compositing rate.
  double copied_bytes = 0;
  /// The part of bytes_in received while no other rank of its node receives
  /// (a gather's root, the one owner of a one-step composite): at the node's
  /// bandwidth, not a rank's share.
  double bytes_in_alone = 0;
};

/// Per rank: the rounds of `options`' schedule, then the final parts to
/// owners. With options.transport shared, the in-place path instead
/// (composite/shared_composite.hpp): every rank's drawn bands read and the
/// outputs written, as pixels at the scan rate, an equal share per rank (the
/// ranks claim the rows as they come free); no bytes; two rounds (an
/// allgather and a barrier). `automatic` is the message path: a model cannot know
/// where "auto" would have found one node.
std::vector<CompositeWork> composite_work(const CompositeBatch& batch,
                                          const CompositeOptions& options);
/// Per rank: the batch's composited images not on `root` sent to it; with
/// `transport` shared, root copies every image whole from its owner's
/// segment (two rounds, no bytes).
std::vector<CompositeWork> gather_work(const CompositeBatch& batch, int root,
                                       CompositeTransport transport = CompositeTransport::messages);

/// Seconds of one rank's work on `network`.
double work_seconds(const CompositeWork& work, const NetworkModel& network);
/// Seconds of a collective: its busiest rank.
double collective_seconds(std::span<const CompositeWork> work, const NetworkModel& network);
/// The busiest rank's work (what a measured collective's time is fitted to);
/// `work` must not be empty.
const CompositeWork& busiest_work(std::span<const CompositeWork> work, const NetworkModel& network);

/// The compositing and scan rates that make the model meet measured
/// collectives best (least squares over the samples, whose active pixels
/// differ while their scanned pixels do not). The per-round latency stays
/// the network's: at 2 ranks every collective has one round per scanned
/// range, so no sample can tell a round from its scan, and on a node it is
/// microseconds. Where the samples cannot separate the rates (one sample,
/// or the same bytes in each), both are scaled by one factor to meet the
/// samples' total; if the latency alone exceeds what was measured, the
/// latency is fitted instead. `work[s]` is the busiest rank's work of
/// sample s, `seconds[s]` its measured time without waiting for the last
/// rank to arrive. Unchanged without samples.
NetworkModel fit_network(std::span<const CompositeWork> work, std::span<const double> seconds,
                         NetworkModel network);

}  // namespace cinesched
