#pragma once
/// @brief MeasuredRun: what replay knows of a recorded run.
///
/// Read from any of the three files a run leaves or a study makes:
/// - a Chrome trace written by `render --trace` (each task's measured span
///   per rank; the run's summary under its "cinesched" key),
/// - a run.json (per-rank render costs and phase totals only),
/// - a synth-trace file (per-block render costs at the paper's rank counts).
/// Measured collectives are kept without the wait for the last rank to
/// arrive, so that imbalance is not counted twice when replayed.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "composite/compositor.hpp"
#include "tasks/job.hpp"

namespace cinesched {

/// Bad replay input: the message names the file and the position (byte
/// offset of a syntax error, or the path of the field: "per_rank[1].render_costs[3]").
class MeasuredRunError : public std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// The share of a core a running collective takes from the local tasks
/// beside it when the recorded run does not measure it (a run.json, a
/// synth-trace file, a trace without its threads' CPU times): fitted on
/// the 2-core VM of docs/PERFORMANCE.md, where a 512^2 PNG write alone took
/// 9.4-9.6 ms and beside A1's composites 11.7 ms, which full sharing (1.0)
/// would make 8.4 ms of work and half a core 9.5. A trace that has them
/// measures its own (MeasuredRun::collective_core_share).
inline constexpr double kCollectiveCoreShare = 0.5;

/// The share of a core a collective takes from the local tasks beside it
/// while it waits for its last rank to arrive: Open MPI polls there (with
/// mpi_yield_when_idle, as tools/env.sh sets it). Measured on the 2-core VM
/// of docs/PERFORMANCE.md: over every policy's runs of the validation jobs
/// the model was made on, a render lost 12.2 % of the time it spent beside a
/// collective waiting for its last rank (wall beyond thread CPU time), which
/// a thread of 0.14 beside it on one core takes (0.14 / 1.14). A recorded
/// run rarely measures its own: A1's renders do not overlap its waits.
inline constexpr double kCollectiveWaitShare = 0.14;

/// The longest time a recorded run may give a task or a phase: a million
/// seconds (11.6 days). Longer ones are refused as input, naming the field.
inline constexpr double kMaxRecordedSeconds = 1e6;

struct MeasuredCollective {
  std::string name;  // the task's name in the plan ("C(3)", "MC(0..39)")
  std::string kind;  // composite, multi_composite, gather
  /// From the last rank's arrival to its end on the slowest rank, at full
  /// speed: its time on a core shared with the rank's busy threads taken out;
  /// in place (composite_transport shared) with thread CPU times, at most
  /// its ranks' least CPU time.
  double work_seconds = 0;
};

/// How a run's composite calls moved pixels: C(i) and MC calls, and
/// gathers, in place through a node-shared arena (composite/shared_composite.hpp)
/// or as messages. Under transport auto a call falls back to messages
/// where it cannot run in place (no arena, an input outside it, no room
/// for the outputs).
struct CompositeCalls {
  std::uint64_t composites_in_place = 0, composites_as_messages = 0;
  std::uint64_t gathers_in_place = 0, gathers_as_messages = 0;
  /// "shared" where every call ran in place, "messages" where none did,
  /// "mixed" otherwise, "none" without any call.
  std::string used() const;
  /// The one transport a model of the run takes for its composites: that of
  /// most of its composite calls (of its gathers if it made none; messages
  /// on a tie, or with no call).
  CompositeTransport modelled() const;
  friend bool operator==(const CompositeCalls&, const CompositeCalls&) = default;
};

struct MeasuredRun {
  std::string source;         // "trace", "run.json" or "synth-trace"
  Job job;                    // as recorded; job.out empty
  std::string policy;         // the policy whose plan ran ("" for synth-trace)
  int threads = 1;            // worker threads per rank
  double cores_per_rank = 0;  // what the rank's threads shared (0: unknown, a core each)
  bool images_written = false;
  std::vector<int> rank_counts;  // what the file holds costs for
  int ranks = 0;                 // the rank count selected
  /// R(p,i) seconds at [p * images + i]: from a trace the work at full speed:
  /// with one worker per rank and thread CPU times, the render's CPU time;
  /// otherwise its time on a core shared with the rank's other busy threads
  /// taken out.
  std::vector<double> render;
  std::vector<double> active_pixels;  // sub-image (p,i)'s non-background pixels
  /// Pixels of sub-image (p,i)'s written span, which the compositor scans
  /// (empty: every pixel, as files recorded before it was kept say).
  std::vector<double> written_pixels;
  /// The index of that span's first pixel, where its active pixels lie
  /// (empty: unknown, as files recorded before it was kept say).
  std::vector<double> written_first;
  /// Pixels of sub-image (p,i)'s drawn bands (Image::drawn()), all of it the
  /// compositor reads (empty: the written span, as files recorded before
  /// they were kept say).
  std::vector<double> drawn_pixels;
  double write_seconds_per_image = 0;
  /// How the recorded run's composites moved pixels between ranks, as a
  /// model takes it: "messages", "shared" (in place through a node-shared
  /// arena, composite/shared_composite.hpp), or "" where it measured none
  /// (a synth-trace file). From the summary's composite_transport_calls
  /// where it has them (CompositeCalls::modelled), else its
  /// composite_transport_used, else its composite_transport with "auto"
  /// inferred: shared where no rank sent a byte (per_rank bytes_sent) under
  /// an unlimited budget, messages otherwise; a file recorded before the
  /// key composited with messages (composite_transport_basis says which).
  /// job.compositor.transport holds the same (what ImageCostModel models;
  /// replay may replace it).
  std::string composite_transport;
  /// The summary's composite_transport as asked for ("auto", "messages",
  /// "shared"; "" where the file does not say).
  std::string requested_composite_transport;
  /// The summary's composite_transport_used ("shared", "messages", "mixed",
  /// "none"; "" where the file does not say) and composite_transport_calls.
  std::string recorded_composite_transport_used;
  std::optional<CompositeCalls> composite_calls;
  /// Where composite_transport came from: "recorded" (the run recorded what
  /// its composites took), "inferred" (auto, from the bytes sent and the
  /// budget), "asked" (messages or shared, which never fall back), "assumed"
  /// (a file recorded before the key: messages), "" (a synth-trace file).
  std::string composite_transport_basis;
  std::vector<MeasuredCollective> collectives;  // trace only
  double composite_busy_seconds = 0;  // run.json: least composite+gather busy time of any rank
  /// What the recorded run took (its summary's total_seconds; 0 for a
  /// synth-trace file, which ran no plan): replay checks itself against it.
  double recorded_total_seconds = 0;
  /// The share of a core a running collective takes from the local tasks
  /// beside it, as replay and the simulator use it (collective_threads):
  /// kCollectiveCoreShare unless a caller sets another.
  double collective_core_share = kCollectiveCoreShare;
  /// The same share as the recorded run measured it, from a trace with
  /// every task's thread CPU time (tdur): the CPU time over the time from
  /// the last arrival to the end of the collectives that ran beside a local
  /// task of their rank. 0 with no sample. Reported beside the share used,
  /// not used: on the validation jobs it predicted worse than the constant
  /// (docs/PERFORMANCE.md, "Replay against reality").
  double measured_collective_core_share = 0;
  int measured_collective_core_share_samples = 0;
  /// The share of a core a collective takes while it waits for its last
  /// rank (the simulator's waiting_collective_threads; the trace's tasks
  /// have it taken out): kCollectiveWaitShare unless a caller sets another.
  double collective_wait_share = kCollectiveWaitShare;
  /// What the recorded run's waits took: the thread CPU time over the wall
  /// time of the collectives that waited for their last rank beside a local
  /// task of their rank most of their time (3/4 or more). 0 with no sample.
  /// Reported beside the share used, not used (see kCollectiveWaitShare).
  double measured_collective_wait_share = 0;
  int measured_collective_wait_share_samples = 0;
  /// The share of the recorded run's time that its busiest rank's renders
  /// waited for a core beyond all the CPU time its communication thread took:
  /// what other processes on the machine took from the run, at least. From
  /// a trace with thread CPU times of a run with one worker per rank (a
  /// render then runs on its one thread); negative: unknown.
  double lost_to_other_processes = -1;
  /// Where collective_core_share came from, and what the run measured, for
  /// replay's assumptions.
  std::string collective_core_share_source() const;
  std::string collective_wait_share_source() const;

  double r(int p, int i) const { return render[std::size_t(p) * job.images + i]; }
};

/// Reads `file`; `ranks` selects a rank count of a synth-trace file (needed
/// when it holds several) and must match the recorded one otherwise. Throws
/// MeasuredRunError for anything malformed, inconsistent or missing.
MeasuredRun read_measured_run(const std::filesystem::path& file, std::optional<int> ranks);

/// The paper's Figure 3 for the run's render costs, as CSV
/// `image,slowest_rank,slowest_rank_seconds,limiting_rank,limiting_rank_seconds`:
/// per image i, max_p R(p,i) (what Algorithm 1 waits for; its slowest rank
/// may change from image to image) beside R(q,i) of the one rank q with the
/// largest sum over all images (what bounds Algorithms 2-4).
std::string render_profile_csv(const MeasuredRun& run);

/// sum_i max_p R(p,i): Algorithm 1's render time (paper eq. 1).
double render_sum_of_max(const MeasuredRun& run);
/// max_p sum_i R(p,i): the render time of Algorithms 2-4 (eqs. 2-4).
double render_max_of_sum(const MeasuredRun& run);

/// The same from text already read (`name` for messages): for tests and fuzzing.
MeasuredRun parse_measured_run(const std::string& text, const std::string& name,
                               std::optional<int> ranks);

}  // namespace cinesched
