#pragma once
/// @brief TraceRecorder: an Observer that keeps every task run it sees.
///
/// Under the Executor a recorder sees its own rank; under the Simulator one
/// recorder sees every rank. The records feed run.json (time per kind,
/// per-task costs) and a Chrome trace event file (`{"traceEvents": [...]}`,
/// one pid per rank, a counter track for reserved bytes) that Perfetto and
/// chrome://tracing open. Each task event has its thread's CPU time as
/// Chrome's `tdur` (µs) beside its wall time `dur`: replay measures from it
/// the share of a core a collective takes.
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include <cinesched/runtime/comm.hpp>
#include <cinesched/runtime/observer.hpp>

namespace cinesched {

struct TaskRecord {
  TaskId id;
  std::string kind;
  std::string name;
  int rank;
  int worker;
  double start_seconds;
  double end_seconds;
  std::vector<std::int64_t> args;
  /// The running thread's CPU time over the task (TaskView::cpu_seconds).
  double cpu_seconds = 0;
  double seconds() const { return end_seconds - start_seconds; }
};

struct ReservationSample {
  int rank;
  double seconds;
  std::uint64_t bytes;
};

class TraceRecorder : public Observer {
 public:
  void on_task_end(const TaskView& view) override;
  void on_reserved(int rank, double seconds, std::uint64_t bytes) override;

  /// Copies, so a caller may read while tasks still run.
  std::vector<TaskRecord> records() const;
  std::vector<ReservationSample> reservations() const;
  /// Forgets every record and sample (a warm-up step's, say).
  void clear();
  /// Sum of the durations of the recorded tasks of `kind`.
  double seconds_of(const std::string& kind) const;

  /// Gathers every rank's records to rank 0 of `comm` and writes the Chrome
  /// trace there (collective: every rank calls it). `metadata_json`, if not
  /// empty, is a JSON text that goes under the file's top-level "cinesched"
  /// key (rank 0's is written): what the run was, so that the trace alone can
  /// be replayed. Both make the file's missing directories.
  void write_chrome_trace(const Comm& comm, const std::string& path,
                          const std::string& metadata_json = {}) const;
  /// Writes the records of every rank this recorder saw, no MPI: for a
  /// simulated run, whose one recorder observes all ranks.
  void write_chrome_trace(const std::string& path, const std::string& metadata_json = {}) const;

 private:
  mutable std::mutex mutex_;
  std::vector<TaskRecord> records_;
  std::vector<ReservationSample> reservations_;
};

}  // namespace cinesched
