#include "runtime/trace.hpp"

#include <climits>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace cinesched {

void TraceRecorder::on_task_end(const TaskView& view) {
  std::lock_guard lock(mutex_);
  records_.push_back({view.id, view.task.kind, view.task.name, view.rank, view.worker,
                      view.start_seconds, view.end_seconds, view.task.args});
}

void TraceRecorder::on_reserved(int, double seconds, std::uint64_t bytes) {
  std::lock_guard lock(mutex_);
  reservations_.push_back({seconds, bytes});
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

void TraceRecorder::write_chrome_trace(const Comm& comm, const std::string& path) const {
  nlohmann::json events = nlohmann::json::array();
  for (const TaskRecord& r : records()) {
    events.push_back({{"name", r.name},
                      {"cat", r.kind},
                      {"ph", "X"},
                      {"ts", r.start_seconds * 1e6},
                      {"dur", r.seconds() * 1e6},
                      {"pid", comm.rank()},
                      {"tid", r.worker == kCommThread ? std::string("comm") : "worker " + std::to_string(r.worker)},
                      {"args", {{"args", r.args}}}});
  }
  for (const ReservationSample& s : reservations()) {
    events.push_back({{"name", "reserved bytes"},
                      {"ph", "C"},
                      {"ts", s.seconds * 1e6},
                      {"pid", comm.rank()},
                      {"args", {{"bytes", s.bytes}}}});
  }
  std::string mine = events.dump();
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
    for (auto& e : nlohmann::json::parse(all.substr(offsets[r], lengths[r]))) merged.push_back(std::move(e));
    merged.push_back({{"name", "process_name"}, {"ph", "M"}, {"pid", r}, {"args", {{"name", "rank " + std::to_string(r)}}}});
  }
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write trace file '" + path + "'");
  out << nlohmann::json{{"traceEvents", merged}, {"displayTimeUnit", "ms"}}.dump() << '\n';
}

}  // namespace cinesched
