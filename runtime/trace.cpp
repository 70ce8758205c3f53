#include "runtime/trace.hpp"

#include <climits>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

namespace cinesched {
namespace {

// Chrome trace events of tasks and reservation samples, each with its own
// rank as pid: what both the gathered and the single-process file hold.
nlohmann::json chrome_events(const std::vector<TaskRecord>& records,
                             const std::vector<ReservationSample>& samples) {
  nlohmann::json events = nlohmann::json::array();
  for (const TaskRecord& r : records) {
    events.push_back({{"name", r.name},
                      {"cat", r.kind},
                      {"ph", "X"},
                      {"ts", r.start_seconds * 1e6},
                      {"dur", r.seconds() * 1e6},
                      {"tdur", r.cpu_seconds * 1e6},
                      {"pid", r.rank},
                      {"tid", r.worker == kCommThread ? std::string("comm")
                                                      : "worker " + std::to_string(r.worker)},
                      {"args", {{"args", r.args}}}});
  }
  for (const ReservationSample& s : samples) {
    events.push_back({{"name", "reserved bytes"},
                      {"ph", "C"},
                      {"ts", s.seconds * 1e6},
                      {"pid", s.rank},
                      {"args", {{"bytes", s.bytes}}}});
  }
  return events;
}

nlohmann::json process_name(int rank) {
  return {{"name", "process_name"},
          {"ph", "M"},
          {"pid", rank},
          {"args", {{"name", "rank " + std::to_string(rank)}}}};
}

// `metadata_json` is parsed before the file is opened: a bad one leaves no file.
void write_trace_file(const std::string& path, const nlohmann::json& events,
                      const std::string& metadata_json) {
  nlohmann::json file{{"traceEvents", events}, {"displayTimeUnit", "ms"}};
  if (!metadata_json.empty()) file["cinesched"] = nlohmann::json::parse(metadata_json);
  // A new directory as a database's (tasks/database_directory.hpp): the
  // caller's checks accept a path whose directories can be made.
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  std::error_code ec;  // a directory that cannot be made fails the open below
  if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write trace file '" + path + "'");
  out << file.dump() << '\n';
  if (!out.flush()) throw std::runtime_error("cannot write trace file '" + path + "'");
}

}  // namespace

void TraceRecorder::clear() {
  std::lock_guard lock(mutex_);
  records_.clear();
  reservations_.clear();
}

void TraceRecorder::on_task_end(const TaskView& view) {
  std::lock_guard lock(mutex_);
  records_.push_back({view.id, view.task.kind, view.task.name, view.rank, view.worker,
                      view.start_seconds, view.end_seconds, view.task.args, view.cpu_seconds});
}

void TraceRecorder::on_reserved(int rank, double seconds, std::uint64_t bytes) {
  std::lock_guard lock(mutex_);
  reservations_.push_back({rank, seconds, bytes});
}

std::vector<TaskRecord> TraceRecorder::records() const {
  std::lock_guard lock(mutex_);
  return records_;
}

std::vector<ReservationSample> TraceRecorder::reservations() const {
  std::lock_guard lock(mutex_);
  return reservations_;
}

double TraceRecorder::seconds_of(const std::string& kind) const {
  std::lock_guard lock(mutex_);
  double total = 0;
  for (const TaskRecord& r : records_) {
    if (r.kind == kind) total += r.seconds();
  }
  return total;
}

void TraceRecorder::write_chrome_trace(const Comm& comm, const std::string& path,
                                       const std::string& metadata_json) const {
  std::string mine = chrome_events(records(), reservations()).dump();
  // MPI counts are int: refuse a trace too large to gather, on every rank.
  long long total_length = 0, my_length = (long long)mine.size();
  check_mpi(MPI_Allreduce(&my_length, &total_length, 1, MPI_LONG_LONG, MPI_SUM, comm.handle()),
            "MPI_Allreduce");
  if (total_length > INT_MAX) {
    throw std::runtime_error("the trace of this run (" + std::to_string(total_length) +
                             " bytes) is too large to gather into one file");
  }
  int length = int(mine.size());
  std::vector<int> lengths(comm.size());
  check_mpi(MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, comm.handle()),
            "MPI_Gather");
  std::vector<int> offsets(comm.size(), 0);
  std::string all;
  if (comm.rank() == 0) {
    int total = 0;
    for (int r = 0; r < comm.size(); ++r) {
      offsets[r] = total;
      total += lengths[r];
    }
    all.resize(total);
  }
  check_mpi(MPI_Gatherv(mine.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(),
                        MPI_CHAR, 0, comm.handle()),
            "MPI_Gatherv");
  if (comm.rank() != 0) return;
  nlohmann::json merged = nlohmann::json::array();
  for (int r = 0; r < comm.size(); ++r) {
    for (auto& e : nlohmann::json::parse(all.substr(offsets[r], lengths[r])))
      merged.push_back(std::move(e));
    merged.push_back(process_name(r));
  }
  write_trace_file(path, merged, metadata_json);
}

void TraceRecorder::write_chrome_trace(const std::string& path,
                                       const std::string& metadata_json) const {
  const std::vector<TaskRecord> tasks = records();
  const std::vector<ReservationSample> samples = reservations();
  nlohmann::json events = chrome_events(tasks, samples);
  std::set<int> ranks;
  for (const TaskRecord& r : tasks) ranks.insert(r.rank);
  for (const ReservationSample& s : samples) ranks.insert(s.rank);
  for (int r : ranks) events.push_back(process_name(r));
  write_trace_file(path, events, metadata_json);
}

}  // namespace cinesched
