#include "tasks/measured_run.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "composite/compositor.hpp"
#include "runtime/memory_budget.hpp"
#include "tasks/input_file.hpp"
#include "tasks/task_kinds.hpp"

namespace cinesched {
namespace {

using nlohmann::json;

// Field access that names where in the file a value is wrong.
class Reader {
 public:
  explicit Reader(std::string name) : name_(std::move(name)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw MeasuredRunError(name_ + ": " + (path.empty() ? "" : path + ": ") + what);
  }

  const json& field(const json& j, const std::string& path, const char* key) const {
    if (!j.is_object()) fail(path, "expected an object");
    auto it = j.find(key);
    if (it == j.end()) fail(path, std::string("missing '") + key + "'");
    return *it;
  }

  std::int64_t integer(const json& v, const std::string& path, std::int64_t lo,
                       std::int64_t hi) const {
    if (!v.is_number_integer()) fail(path, "expected an integer");
    // An unsigned value beyond int64 would wrap to a negative one in the message.
    if (v.is_number_unsigned() && v.get<std::uint64_t>() > std::uint64_t(INT64_MAX)) {
      fail(path, fmt::format("{} is outside {}..{}", v.get<std::uint64_t>(), lo, hi));
    }
    const std::int64_t x = v.get<std::int64_t>();
    if (x < lo || x > hi) fail(path, fmt::format("{} is outside {}..{}", x, lo, hi));
    return x;
  }

  double non_negative(const json& v, const std::string& path) const {
    if (!v.is_number()) fail(path, "expected a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < 0) fail(path, fmt::format("{} is negative or not finite", x));
    return x;
  }

  // A recorded duration: at most kMaxRecordedSeconds, so that no sum or
  // prediction made of it overflows into numbers of hundreds of digits.
  double seconds(const json& v, const std::string& path, double unit = 1) const {
    const double x = non_negative(v, path) * unit;
    if (x > kMaxRecordedSeconds) {
      fail(path, fmt::format("{:.4g} s is more than the {:g} s (11.6 days) a recorded time may be",
                             x, kMaxRecordedSeconds));
    }
    return x;
  }

  std::string string(const json& v, const std::string& path) const {
    if (!v.is_string()) fail(path, "expected a string");
    return v.get<std::string>();
  }

  const json& array(const json& v, const std::string& path, std::size_t size) const {
    if (!v.is_array()) fail(path, "expected an array");
    if (v.size() != size) fail(path, fmt::format("{} entries, expected {}", v.size(), size));
    return v;
  }

  // A parser of ours that throws std::invalid_argument, its message kept.
  template <class Parse>
  auto parsed(const json& v, const std::string& path, Parse parse) const {
    const std::string text = string(v, path);
    try {
      return parse(text);
    } catch (const std::invalid_argument& e) {
      fail(path, e.what());
    }
  }

 private:
  std::string name_;
};

std::string at(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}
std::string at(const std::string& prefix, std::size_t index) {
  return prefix + "[" + std::to_string(index) + "]";
}

// The job fields every summary carries (run.json, a trace's "cinesched",
// a synth-trace file).
void read_job(const Reader& in, const json& s, const std::string& p, MeasuredRun& run) {
  Job& job = run.job;
  job.workload = in.parsed(in.field(s, p, "workload"), at(p, "workload"),
                           [](const std::string& t) { return parse_workload(t); });
  job.camera = in.parsed(in.field(s, p, "camera"), at(p, "camera"),
                         [](const std::string& t) { return parse_camera_set(t); });
  job.images = int(in.integer(in.field(s, p, "images"), at(p, "images"), 1, 100000));
  const std::string type = in.string(in.field(s, p, "image_type"), at(p, "image_type"));
  if (type != "static" && type != "explorable") {
    in.fail(at(p, "image_type"), "'" + type + "' (allowed: static, explorable)");
  }
  job.type = type == "static" ? ImageType::static_color : ImageType::explorable;
  job.width = int(in.integer(in.field(s, p, "width"), at(p, "width"), 1, 16384));
  job.height = int(in.integer(in.field(s, p, "height"), at(p, "height"), 1, 16384));
  job.cells = int(in.integer(in.field(s, p, "cells"), at(p, "cells"), 1, 4096));
  if (s.contains("compositor")) {
    job.compositor.algorithm = in.parsed(s["compositor"], at(p, "compositor"),
                                         [](const std::string& t) { return parse_compositor(t); });
  }
  if (s.contains("budget_bytes") && !s["budget_bytes"].is_string()) {
    job.budget_bytes =
        std::uint64_t(in.integer(s["budget_bytes"], at(p, "budget_bytes"), 1, INT64_MAX));
  }
}

// per_rank[p].render_costs and .active_pixels of `ranks` ranks.
void read_per_rank(const Reader& in, const json& per_rank, const std::string& p, int ranks,
                   MeasuredRun& run, bool costs_from_here) {
  const int n = run.job.images;
  const double pixels = double(run.job.width) * run.job.height;
  in.array(per_rank, p, std::size_t(ranks));
  // Every entry's arrays hold their n values before ranks x n are allocated:
  // a small file that claims many ranks and images is refused, not given
  // gigabytes of zeros first.
  for (std::size_t e = 0; e < per_rank.size(); ++e) {
    const json& entry = per_rank[e];
    const std::string q = at(p, e);
    if (costs_from_here) in.array(in.field(entry, q, "render_costs"), at(q, "render_costs"), n);
    if (!entry.contains("active_pixels")) {
      in.fail(q, "missing 'active_pixels' (recorded before cinesched 0.2? record it again)");
    }
    in.array(entry["active_pixels"], at(q, "active_pixels"), n);
    if (entry.contains("written_pixels")) {
      in.array(entry["written_pixels"], at(q, "written_pixels"), n);
    }
    if (entry.contains("written_first")) {
      if (!entry.contains("written_pixels")) {
        in.fail(at(q, "written_first"), "given without 'written_pixels'");
      }
      in.array(entry["written_first"], at(q, "written_first"), n);
    }
    if (entry.contains("drawn_pixels")) {
      if (!entry.contains("written_pixels")) {
        in.fail(at(q, "drawn_pixels"), "given without 'written_pixels'");
      }
      in.array(entry["drawn_pixels"], at(q, "drawn_pixels"), n);
    }
  }
  std::vector<char> seen(std::size_t(ranks), 0);
  run.render.assign(std::size_t(ranks) * n, 0.0);
  run.active_pixels.assign(std::size_t(ranks) * n, 0.0);
  // Written spans are optional (files from before they were kept): a rank
  // without them counts as having written every pixel, as it then did.
  const bool any_written = std::any_of(per_rank.begin(), per_rank.end(), [](const json& e) {
    return e.is_object() && e.contains("written_pixels");
  });
  run.written_pixels.assign(any_written ? std::size_t(ranks) * n : 0, pixels);
  // Where the spans start, likewise: a rank without a span starts at 0.
  const bool any_first = std::any_of(per_rank.begin(), per_rank.end(), [](const json& e) {
    return e.is_object() && e.contains("written_first");
  });
  run.written_first.assign(any_first ? std::size_t(ranks) * n : 0, 0.0);
  // Drawn bands, likewise: a rank without them reads its written spans.
  const bool any_drawn = std::any_of(per_rank.begin(), per_rank.end(), [](const json& e) {
    return e.is_object() && e.contains("drawn_pixels");
  });
  run.drawn_pixels.assign(any_drawn ? std::size_t(ranks) * n : 0, -1.0);
  double least_composite = INFINITY;
  for (std::size_t e = 0; e < per_rank.size(); ++e) {
    const json& entry = per_rank[e];
    const std::string q = at(p, e);
    const int rank = int(in.integer(in.field(entry, q, "rank"), at(q, "rank"), 0, ranks - 1));
    if (seen[rank]++) in.fail(at(q, "rank"), fmt::format("rank {} appears twice", rank));
    if (costs_from_here) {
      const json& costs = in.array(in.field(entry, q, "render_costs"), at(q, "render_costs"), n);
      for (int i = 0; i < n; ++i) {
        run.render[std::size_t(rank) * n + i] =
            in.seconds(costs[i], at(at(q, "render_costs"), std::size_t(i)));
      }
    }
    if (!entry.contains("active_pixels")) {
      in.fail(q, "missing 'active_pixels' (recorded before cinesched 0.2? record it again)");
    }
    const json& active = in.array(entry["active_pixels"], at(q, "active_pixels"), n);
    for (int i = 0; i < n; ++i) {
      const double a = in.non_negative(active[i], at(at(q, "active_pixels"), std::size_t(i)));
      if (a > pixels)
        in.fail(at(at(q, "active_pixels"), std::size_t(i)), "more than the image's pixels");
      run.active_pixels[std::size_t(rank) * n + i] = a;
    }
    if (entry.contains("written_pixels")) {
      const std::string w = at(q, "written_pixels");
      const json& written = entry["written_pixels"];
      for (int i = 0; i < n; ++i) {
        const double a = run.active_pixels[std::size_t(rank) * n + i];
        const double x = in.non_negative(written[i], at(w, std::size_t(i)));
        if (x > pixels) in.fail(at(w, std::size_t(i)), "more than the image's pixels");
        if (x < a) in.fail(at(w, std::size_t(i)), "fewer than its active pixels");
        run.written_pixels[std::size_t(rank) * n + i] = x;
      }
      if (any_first && !entry.contains("written_first")) {
        in.fail(q, "missing 'written_first' (other ranks have it)");
      }
    }
    if (entry.contains("written_first")) {
      const std::string w = at(q, "written_first");
      const json& first = entry["written_first"];
      for (int i = 0; i < n; ++i) {
        const double x = in.non_negative(first[i], at(w, std::size_t(i)));
        if (x + run.written_pixels[std::size_t(rank) * n + i] > pixels) {
          in.fail(at(w, std::size_t(i)), "its span ends past the image's pixels");
        }
        run.written_first[std::size_t(rank) * n + i] = x;
      }
    }
    if (entry.contains("drawn_pixels")) {
      const std::string w = at(q, "drawn_pixels");
      const json& drawn = entry["drawn_pixels"];
      for (int i = 0; i < n; ++i) {
        const std::size_t k = std::size_t(rank) * n + i;
        const double x = in.non_negative(drawn[i], at(w, std::size_t(i)));
        if (x > run.written_pixels[k]) in.fail(at(w, std::size_t(i)), "more than its written span");
        if (x < run.active_pixels[k])
          in.fail(at(w, std::size_t(i)), "fewer than its active pixels");
        run.drawn_pixels[k] = x;
      }
    }
    if (entry.contains("composite_seconds")) {
      double c = in.seconds(entry["composite_seconds"], at(q, "composite_seconds"));
      // Wall time, as the replay's rates are: composite_seconds counts only
      // the time compositing ran on a core.
      if (entry.contains("composite_wait_seconds")) {
        c += in.seconds(entry["composite_wait_seconds"], at(q, "composite_wait_seconds"));
      }
      if (entry.contains("gather_seconds")) {
        c += in.seconds(entry["gather_seconds"], at(q, "gather_seconds"));
      }
      least_composite = std::min(least_composite, c);
    }
    if (entry.contains("write_seconds")) {
      run.write_seconds_per_image += in.seconds(entry["write_seconds"], at(q, "write_seconds")) / n;
    }
  }
  for (std::size_t k = 0; k < run.drawn_pixels.size(); ++k) {
    if (run.drawn_pixels[k] < 0) run.drawn_pixels[k] = run.written_pixels[k];
  }
  run.composite_busy_seconds = std::isfinite(least_composite) ? least_composite : 0;
}

// What the run's composites took. Recorded where the summary has
// composite_transport_used (and its calls); otherwise what composite_transport
// "auto" became, inferred: the Session composites in place wherever it can,
// and then no rank sends a byte; under a budget it makes no arena.
void read_composite_transport(const Reader& in, const json& s, const std::string& p,
                              MeasuredRun& run) {
  CompositeTransport transport = CompositeTransport::messages;  // before the key was kept
  run.composite_transport_basis = "assumed";
  if (s.contains("composite_transport")) {
    run.requested_composite_transport =
        in.string(s["composite_transport"], at(p, "composite_transport"));
    transport = in.parsed(s["composite_transport"], at(p, "composite_transport"),
                          [](const std::string& t) { return parse_composite_transport(t); });
    run.composite_transport_basis = "asked";
  }
  if (s.contains("composite_transport_calls")) {
    const std::string q = at(p, "composite_transport_calls");
    const json& c = s["composite_transport_calls"];
    auto count = [&](const char* key) {
      return std::uint64_t(in.integer(in.field(c, q, key), at(q, key), 0, INT64_MAX));
    };
    run.composite_calls = CompositeCalls{.composites_in_place = count("composites_in_place"),
                                         .composites_as_messages = count("composites_as_messages"),
                                         .gathers_in_place = count("gathers_in_place"),
                                         .gathers_as_messages = count("gathers_as_messages")};
  }
  if (s.contains("composite_transport_used")) {
    const std::string q = at(p, "composite_transport_used");
    const std::string used = in.string(s["composite_transport_used"], q);
    if (used != "shared" && used != "messages" && used != "mixed" && used != "none") {
      in.fail(q, "'" + used + "' (allowed: shared, messages, mixed, none)");
    }
    if (run.composite_calls && run.composite_calls->used() != used) {
      in.fail(q, fmt::format("'{}', but composite_transport_calls say '{}'", used,
                             run.composite_calls->used()));
    }
    run.recorded_composite_transport_used = used;
    transport = run.composite_calls ? run.composite_calls->modelled()
                : used == "shared"  ? CompositeTransport::shared
                                    : CompositeTransport::messages;
    run.composite_transport_basis = "recorded";
  } else if (transport == CompositeTransport::automatic) {
    double sent = 0;
    const json& per_rank = s["per_rank"];
    for (std::size_t e = 0; e < per_rank.size(); ++e) {
      const json& entry = per_rank[e];
      for (const char* key : {"bytes_sent", "bytes_received"}) {
        if (entry.contains(key)) {
          sent += in.non_negative(entry[key], at(at(at(p, "per_rank"), e), key));
        }
      }
    }
    transport = sent == 0 && run.job.budget_bytes == kUnlimitedBytes ? CompositeTransport::shared
                                                                     : CompositeTransport::messages;
    run.composite_transport_basis = "inferred";
  }
  run.job.compositor.transport = transport;
  run.composite_transport = std::string(to_string(transport));
}

void read_summary(const Reader& in, const json& s, const std::string& p, MeasuredRun& run,
                  std::optional<int> ranks, bool costs_from_here) {
  read_job(in, s, p, run);
  run.ranks = int(in.integer(in.field(s, p, "ranks"), at(p, "ranks"), 1, 1 << 20));
  run.rank_counts = {run.ranks};
  if (ranks && *ranks != run.ranks) {
    in.fail(at(p, "ranks"), fmt::format("the run was recorded on {} ranks, not {}; for other rank "
                                        "counts replay a synth-trace file (cinesched synth-trace)",
                                        run.ranks, *ranks));
  }
  run.policy = in.string(in.field(s, p, "policy"), at(p, "policy"));
  if (s.contains("policy_details") && s["policy_details"].contains("chosen_policy")) {
    run.policy =
        in.string(s["policy_details"]["chosen_policy"], at(p, "policy_details.chosen_policy"));
  }
  if (s.contains("cores_per_rank")) {
    run.cores_per_rank = in.non_negative(s["cores_per_rank"], at(p, "cores_per_rank"));
  }
  if (s.contains("threads_per_rank")) {
    run.threads = int(in.integer(s["threads_per_rank"], at(p, "threads_per_rank"), 1, 1024));
  }
  if (s.contains("total_seconds")) {
    run.recorded_total_seconds = in.seconds(s["total_seconds"], at(p, "total_seconds"));
  }
  if (s.contains("images_written") && s["images_written"].is_boolean()) {
    run.images_written = s["images_written"].get<bool>();
  }
  read_per_rank(in, in.field(s, p, "per_rank"), at(p, "per_rank"), run.ranks, run, costs_from_here);
  read_composite_transport(in, s, p, run);
}

void read_trace_events(const Reader& in, const json& events, MeasuredRun& run) {
  if (!events.is_array()) in.fail("traceEvents", "expected an array");
  const int n = run.job.images;
  std::vector<char> rendered(std::size_t(run.ranks) * n, 0);
  struct Span {
    std::string kind;
    double last_start = -INFINITY, last_end = -INFINITY;
    int ranks = 0;
  };
  std::map<std::string, Span> spans;
  std::map<std::string, double> collective_work;  // the slowest rank's
  double write_work = 0;
  double images_written = 0;
  // Local tasks per rank, to take out the time they shared a core.
  struct Local {
    double start, end;
    int render_index;  // into run.render, or -1 for a write
  };
  std::vector<std::vector<Local>> locals(std::size_t(run.ranks));
  // A collective's part on one rank: when it started and ended there, and
  // its thread's CPU time (negative: the trace has none).
  struct Part {
    std::string name;
    double start, end, cpu;
  };
  std::vector<std::vector<Part>> parts(std::size_t(run.ranks));
  bool every_cpu = true;  // every task event has its thread CPU time (tdur)
  std::vector<double> render_cpu(std::size_t(run.ranks) * n, 0.0);
  double first_start = INFINITY;  // of any task
  for (std::size_t e = 0; e < events.size(); ++e) {
    const json& ev = events[e];
    const std::string q = at("traceEvents", e);
    if (!ev.is_object()) in.fail(q, "expected an object");
    if (ev.value("ph", std::string()) != "X") continue;  // counters and metadata
    const std::string kind = in.string(in.field(ev, q, "cat"), at(q, "cat"));
    const std::string name = in.string(in.field(ev, q, "name"), at(q, "name"));
    const int rank = int(in.integer(in.field(ev, q, "pid"), at(q, "pid"), 0, run.ranks - 1));
    if (!in.field(ev, q, "ts").is_number()) in.fail(at(q, "ts"), "expected a number");
    const double start = ev["ts"].get<double>() * 1e-6;
    if (!std::isfinite(start)) in.fail(at(q, "ts"), "not finite");
    const double seconds = in.seconds(in.field(ev, q, "dur"), at(q, "dur"), 1e-6);
    first_start = std::min(first_start, start);
    double cpu = -1;
    if (ev.contains("tdur")) {
      cpu = in.seconds(ev["tdur"], at(q, "tdur"), 1e-6);
      // Clock granularity may put a thread's CPU time a little past its wall time.
      cpu = std::min(cpu, seconds);
    } else {
      every_cpu = false;
    }
    const json& args = in.field(in.field(ev, q, "args"), at(q, "args"), "args");
    if (!args.is_array()) in.fail(at(q, "args.args"), "expected an array");
    if (kind == kinds::render) {
      if (args.empty()) in.fail(at(q, "args.args"), "a render names its image");
      const int i = int(in.integer(args[0], at(q, "args.args[0]"), 0, n - 1));
      if (rendered[std::size_t(rank) * n + i]++) {
        in.fail(q, fmt::format("a second render of image {} on rank {}", i, rank));
      }
      run.render[std::size_t(rank) * n + i] = seconds;
      render_cpu[std::size_t(rank) * n + i] = cpu;
      locals[rank].push_back({start, start + seconds, rank * n + i});
    } else if (kind == kinds::write) {
      images_written += double(args.size());
      locals[rank].push_back({start, start + seconds, -1});
    } else if (kind == kinds::composite || kind == kinds::multi_composite ||
               kind == kinds::gather) {
      Span& s = spans[name];
      if (!s.kind.empty() && s.kind != kind) in.fail(at(q, "cat"), "'" + name + "' changes kind");
      s.kind = kind;
      s.last_start = std::max(s.last_start, start);
      s.last_end = std::max(s.last_end, start + seconds);
      ++s.ranks;
      parts[rank].push_back({name, start, start + seconds, cpu});
    } else {
      in.fail(at(q, "cat"), fmt::format("unknown task kind '{}' (allowed: {}, {}, {}, {}, {})",
                                        kind, kinds::render, kinds::composite,
                                        kinds::multi_composite, kinds::gather, kinds::write));
    }
  }
  for (int p = 0; p < run.ranks; ++p) {
    for (int i = 0; i < n; ++i) {
      if (!rendered[std::size_t(p) * n + i]) {
        in.fail("traceEvents", fmt::format("no render of image {} on rank {}", i, p));
      }
    }
  }
  for (const auto& [name, s] : spans) {
    if (s.ranks != run.ranks) {
      in.fail("traceEvents",
              fmt::format("collective '{}' appears on {} of {} ranks", name, s.ranks, run.ranks));
    }
  }
  // The share of a core a running collective takes from the local tasks
  // beside it, measured: over every rank's collectives that ran beside a
  // local task of their rank after their last rank arrived, their threads'
  // CPU time over that time (when the model counts them busy; what a wait
  // for the arrival took, polling, counts too). That is the core the locals
  // lost to them: A1's composites beside a write take 0.12-0.37, where one
  // with nothing beside it runs 0.96-1.0 of its time. The model keeps
  // kCollectiveCoreShare all the same: the simulator's fluid sharing cannot
  // see that a composite beside a write waits for its partner a time slice
  // at a time, and the constant, fitted to such runs, carries part of that
  // wait; replaced by the measured share, the validation jobs' median error
  // rose (docs/PERFORMANCE.md, "Replay against reality").
  if (every_cpu) {
    double cpu = 0, wall = 0;
    int samples = 0;
    for (int p = 0; p < run.ranks; ++p) {
      for (const Part& part : parts[p]) {
        const double from = spans[part.name].last_start;
        if (part.end <= from) continue;
        const bool beside = std::any_of(locals[p].begin(), locals[p].end(), [&](const Local& l) {
          return l.end > from && l.start < part.end;
        });
        if (!beside) continue;
        cpu += part.cpu, wall += part.end - from, ++samples;
      }
    }
    if (samples > 0) {
      run.measured_collective_core_share = std::min(1.0, cpu / wall);
      run.measured_collective_core_share_samples = samples;
    }
    // The same for the waits: the collectives that spent 3/4 of their time
    // or more waiting for their last rank beside a local task of theirs.
    cpu = wall = 0, samples = 0;
    for (int p = 0; p < run.ranks; ++p) {
      for (const Part& part : parts[p]) {
        const double arrived = spans[part.name].last_start;
        const double waited = std::min(arrived, part.end) - part.start;
        if (waited <= 0 || waited < 0.75 * (part.end - part.start)) continue;
        double beside = 0;
        for (const Local& l : locals[p])
          beside += std::max(0.0, std::min(l.end, arrived) - std::max(l.start, part.start));
        if (beside < 0.75 * waited) continue;
        cpu += part.cpu, wall += part.end - part.start, ++samples;
      }
    }
    if (samples > 0) {
      run.measured_collective_wait_share = std::min(1.0, cpu / wall);
      run.measured_collective_wait_share_samples = samples;
    }
  }
  // A render on a rank's one worker runs on a core all its time but when it
  // waits for one: its wall time beyond its CPU time, less every CPU second
  // the rank's communication thread (its one other thread) took, is what
  // something outside the run took (a compile beside a timing).
  if (every_cpu && run.threads == 1) {
    double lost = 0, end = 0;
    for (int p = 0; p < run.ranks; ++p) {
      double waited = 0;
      for (const Local& l : locals[p]) {
        if (l.render_index >= 0) waited += (l.end - l.start) - render_cpu[l.render_index];
        end = std::max(end, l.end);
      }
      for (const Part& part : parts[p]) {
        waited -= part.cpu;
        end = std::max(end, part.end);
      }
      lost = std::max(lost, waited);
    }
    const double first = first_start == INFINITY ? 0 : first_start;
    run.lost_to_other_processes = end > first ? lost / (end - first) : 0;
  }
  const double share = run.collective_core_share;
  const double wait_share = run.collective_wait_share;
  // A task's work: its time at full speed, where `cores` cores were shared
  // by the rank's busy threads (locals; a collective from its last rank's
  // arrival to its end, at `share` of a thread, and before that, polling
  // while it waits, at `wait_share`). The simulator shares a core the same
  // way.
  for (int p = 0; p < run.ranks; ++p) {
    std::vector<std::pair<std::pair<double, double>, double>> busy;  // interval, threads
    for (const Local& l : locals[p]) busy.push_back({{l.start, l.end}, 1.0});
    for (const Part& part : parts[p]) {
      const double arrived = spans[part.name].last_start;
      busy.push_back({{arrived, part.end}, share});
      if (wait_share > 0 && part.start < arrived) {
        busy.push_back({{part.start, std::min(arrived, part.end)}, wait_share});
      }
    }
    // Only what overlaps the task: a long trace stays linear per task.
    auto work = [&](double start, double end) {
      if (end <= start) return 0.0;
      if (run.cores_per_rank <= 0) return end - start;
      std::vector<std::pair<std::pair<double, double>, double>> beside;
      std::vector<double> cuts{start, end};
      for (const auto& [interval, threads] : busy) {
        const auto& [a, b] = interval;
        if (b <= start || a >= end) continue;
        beside.push_back({interval, threads});
        if (a > start) cuts.push_back(a);
        if (b < end) cuts.push_back(b);
      }
      std::sort(cuts.begin(), cuts.end());
      double w = 0;
      for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
        const double mid = 0.5 * (cuts[c] + cuts[c + 1]);
        double threads = 0;
        for (const auto& [interval, weight] : beside) {
          if (interval.first <= mid && mid < interval.second) threads += weight;
        }
        w += (cuts[c + 1] - cuts[c]) * std::min(1.0, run.cores_per_rank / threads);
      }
      return w;
    };
    for (const Local& l : locals[p]) {
      if (l.render_index >= 0) {
        // With one worker a render runs on its one thread: its CPU time is
        // its work, whatever took the core from it (the rank's own
        // collectives, or the other rank's threads on a node's shared cores,
        // which the take-out below cannot see). With more workers the render
        // is on several threads and its time is taken out instead.
        run.render[std::size_t(l.render_index)] =
            every_cpu && run.threads == 1 ? render_cpu[l.render_index] : work(l.start, l.end);
      } else {
        write_work += work(l.start, l.end);
      }
    }
    for (const Part& part : parts[p]) {
      double& w = collective_work[part.name];
      w = std::max(w, work(spans[part.name].last_start, part.end));
    }
  }
  // In place a composite is CPU work on each rank's own thread: on a core
  // shared with a write it waits for time slices, which the fluid take-out
  // above cannot see (A1's in-place C(i) ran 0.1-0.4 of their wall time on
  // a core beside W(i-1), and read 3-5x the per-image cost of a batch run
  // alone). Its ranks' least thread CPU time is the work of the one that
  // waited least for the others; spinning at the barrier counts as CPU on
  // the others.
  if (every_cpu && run.job.compositor.transport == CompositeTransport::shared) {
    std::map<std::string, double> least;
    for (int p = 0; p < run.ranks; ++p) {
      for (const Part& part : parts[p]) {
        auto [it, fresh] = least.try_emplace(part.name, part.cpu);
        if (!fresh) it->second = std::min(it->second, part.cpu);
      }
    }
    for (auto& [name, w] : collective_work) w = std::min(w, least[name]);
  }
  for (const auto& [name, s] : spans)
    run.collectives.push_back({name, s.kind, collective_work[name]});
  run.write_seconds_per_image = images_written > 0 ? write_work / images_written : 0;
}

void read_synth_trace(const Reader& in, const json& top, MeasuredRun& run,
                      std::optional<int> ranks) {
  read_job(in, top, "", run);
  run.policy.clear();
  run.threads = 1;  // single-thread costs: one rank per core, as the paper ran
  run.cores_per_rank = 1;
  const json& counts = in.field(top, "", "rank_counts");
  if (!counts.is_array() || counts.empty()) in.fail("rank_counts", "expected a non-empty array");
  std::optional<std::size_t> chosen;
  for (std::size_t k = 0; k < counts.size(); ++k) {
    const int r = int(in.integer(in.field(counts[k], at("rank_counts", k), "ranks"),
                                 at(at("rank_counts", k), "ranks"), 1, 1 << 20));
    run.rank_counts.push_back(r);
    if (ranks ? r == *ranks : counts.size() == 1) chosen = k;
  }
  if (!chosen) {
    std::string list;
    for (int r : run.rank_counts) list += (list.empty() ? "" : ", ") + std::to_string(r);
    in.fail("rank_counts", ranks ? fmt::format("no costs for {} ranks (it holds {})", *ranks, list)
                                 : "holds rank counts " + list + ": choose one with --ranks");
  }
  run.ranks = run.rank_counts[*chosen];
  const std::string q = at("rank_counts", *chosen);
  read_per_rank(in, in.field(counts[*chosen], q, "per_rank"), at(q, "per_rank"), run.ranks, run,
                true);
  run.write_seconds_per_image = 0;  // nothing was written: the paper's times exclude output
}

MeasuredRun read_any(const Reader& in, const json& top, std::optional<int> ranks);

}  // namespace

MeasuredRun parse_measured_run(const std::string& text, const std::string& name,
                               std::optional<int> ranks) {
  json top;
  try {
    top = parse_json_input(text, name);
  } catch (const InputFileError& e) {  // a key given twice
    throw MeasuredRunError(e.what());
  } catch (const json::parse_error& e) {
    throw MeasuredRunError(fmt::format("{}: byte {}: not valid JSON ({})", name, e.byte, e.what()));
  } catch (const json::exception& e) {  // a number beyond a double (1e400)
    throw MeasuredRunError(fmt::format("{}: not valid JSON ({})", name, e.what()));
  }
  const Reader in(name);
  if (!top.is_object()) in.fail("", "expected a JSON object");
  try {
    return read_any(in, top, ranks);
  } catch (const json::exception& e) {  // a value of the wrong type where a default was read
    throw MeasuredRunError(name + ": " + e.what());
  }
}

namespace {

MeasuredRun read_any(const Reader& in, const json& top, std::optional<int> ranks) {
  MeasuredRun run;
  if (top.contains("traceEvents")) {
    run.source = "trace";
    if (!top.contains("cinesched")) {
      in.fail("",
              "a Chrome trace without the 'cinesched' run summary (not written by "
              "`cinesched render --trace` 0.2 or later)");
    }
    read_summary(in, top["cinesched"], "cinesched", run, ranks, false);
    read_trace_events(in, top["traceEvents"], run);
  } else if (top.value("source", std::string()) == "synth-trace") {
    run.source = "synth-trace";
    read_synth_trace(in, top, run, ranks);
  } else if (top.contains("per_rank")) {
    run.source = "run.json";
    read_summary(in, top, "", run, ranks, true);
  } else {
    in.fail("", "neither a trace (traceEvents), a run.json (per_rank) nor a synth-trace file");
  }
  return run;
}

}  // namespace

std::string CompositeCalls::used() const {
  const std::uint64_t in_place = composites_in_place + gathers_in_place;
  const std::uint64_t messages = composites_as_messages + gathers_as_messages;
  if (in_place == 0) return messages == 0 ? "none" : "messages";
  return messages == 0 ? "shared" : "mixed";
}

CompositeTransport CompositeCalls::modelled() const {
  const bool composites = composites_in_place + composites_as_messages > 0;
  const std::uint64_t in_place = composites ? composites_in_place : gathers_in_place;
  const std::uint64_t messages = composites ? composites_as_messages : gathers_as_messages;
  return in_place > messages ? CompositeTransport::shared : CompositeTransport::messages;
}

MeasuredRun read_measured_run(const std::filesystem::path& file, std::optional<int> ranks) {
  std::string text;
  try {
    text = read_input_file(file, kMaxRecordedRunBytes);
  } catch (const InputFileError& e) {
    throw MeasuredRunError(e.what());
  }
  return parse_measured_run(text, file.string(), ranks);
}

namespace {

// Where a share replay uses came from (the constant `assumed`, as `origin`
// says, or given by a caller), and what the recorded run measured of it.
struct ShareSource {
  double used, assumed;
  const char* origin;    // "fitted", "measured"
  const char* measured;  // "measured {}", with the value's place
  const char* samples;   // "collective{} beside local tasks", with the plural's place
  const char* none;      // why a trace measures none
};

std::string share_source(const ShareSource& s, const std::string& source, double measured,
                         int samples) {
  std::string text = s.used == s.assumed
                         ? fmt::format("assumed: {:g}, {} on a 2-core VM", s.assumed, s.origin)
                         : fmt::format("given: {:g}", s.used);
  if (samples > 0) {
    return text + fmt::format(fmt::runtime(std::string("; this run ") + s.measured +
                                           " (thread CPU over wall time of {} " + s.samples +
                                           "), not used"),
                              fmt::format("{:.3g}", measured), samples, samples == 1 ? "" : "s");
  }
  return text + (source == "trace" ? std::string("; the trace measures none (") + s.none +
                                         ", or no thread CPU times)"
                                   : "; a " + source + " has no per-task CPU times");
}

}  // namespace

std::string MeasuredRun::collective_core_share_source() const {
  return share_source({collective_core_share, kCollectiveCoreShare, "fitted", "measured {}",
                       "collective{} beside local tasks", "no collective beside a local task"},
                      source, measured_collective_core_share,
                      measured_collective_core_share_samples);
}

std::string MeasuredRun::collective_wait_share_source() const {
  return share_source(
      {collective_wait_share, kCollectiveWaitShare, "measured", "'s waits took {}",
       "collective{} waiting beside local tasks", "no collective waited beside a local task"},
      source, measured_collective_wait_share, measured_collective_wait_share_samples);
}

std::string render_profile_csv(const MeasuredRun& run) {
  const int n = run.job.images;
  int limiting = 0;
  double worst = -1;
  for (int p = 0; p < run.ranks; ++p) {
    double sum = 0;
    for (int i = 0; i < n; ++i) sum += run.r(p, i);
    if (sum > worst) worst = sum, limiting = p;
  }
  std::string csv = "image,slowest_rank,slowest_rank_seconds,limiting_rank,limiting_rank_seconds\n";
  for (int i = 0; i < n; ++i) {
    int slowest = 0;
    for (int p = 1; p < run.ranks; ++p) {
      if (run.r(p, i) > run.r(slowest, i)) slowest = p;
    }
    csv += fmt::format("{},{},{:.6g},{},{:.6g}\n", i, slowest, run.r(slowest, i), limiting,
                       run.r(limiting, i));
  }
  return csv;
}

double render_sum_of_max(const MeasuredRun& run) {
  double total = 0;
  for (int i = 0; i < run.job.images; ++i) {
    double slowest = 0;
    for (int p = 0; p < run.ranks; ++p) slowest = std::max(slowest, run.r(p, i));
    total += slowest;
  }
  return total;
}

double render_max_of_sum(const MeasuredRun& run) {
  double worst = 0;
  for (int p = 0; p < run.ranks; ++p) {
    double sum = 0;
    for (int i = 0; i < run.job.images; ++i) sum += run.r(p, i);
    worst = std::max(worst, sum);
  }
  return worst;
}

}  // namespace cinesched
