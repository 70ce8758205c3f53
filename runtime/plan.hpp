#pragma once
/// @brief Plan: a validated DAG of tasks over sized data items.
///
/// A Plan says what runs where and what it needs, never how: the real
/// Executor and a simulated one run the same Plan. Tasks are kept in
/// insertion order, which is the plan's sequential order: every dependency
/// comes earlier, collectives run in this order on every rank, and the memory
/// budget admits tasks in this order (see runtime/scheduler.hpp).
///
/// Example:
///   Plan plan(2);
///   DataId a = plan.add_data("a@0", 0, 1024);
///   plan.add_task({.kind = "produce", .name = "P", .rank = 0, .outputs = {a}});
///   plan.add_task({.kind = "consume", .name = "Q", .rank = 0, .inputs = {a}});
///   plan.validate();
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace cinesched {

using TaskId = std::uint32_t;
using DataId = std::uint32_t;

/// Placement of a task that runs on every rank of the communicator at once.
inline constexpr int kCollective = -1;

/// A piece of data living on one rank, with the bytes it occupies there.
struct DataItem {
  std::string name;
  int rank = 0;
  std::uint64_t bytes = 0;
};

struct Task {
  std::string kind;  // what body runs it ("render", "composite", ...)
  std::string name;  // unique, for messages and traces ("R(2,17)")
  int rank = kCollective;  // one rank, or kCollective
  std::vector<DataId> inputs;
  std::vector<DataId> outputs;
  std::vector<TaskId> after;  // ordering edges that carry no data
  std::uint64_t scratch_bytes = 0;  // per participating rank, held while running
  int priority = 0;  // among ready local tasks, higher first
  std::vector<std::int64_t> args;  // opaque to the runtime: what the body works on

  bool collective() const { return rank == kCollective; }
  bool runs_on(int r) const { return collective() || rank == r; }
};

/// Thrown by Plan::validate; the message names the offending task.
class PlanError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Plan {
 public:
  explicit Plan(int ranks);

  DataId add_data(std::string name, int rank, std::uint64_t bytes);
  TaskId add_task(Task task);

  int ranks() const { return ranks_; }
  const std::vector<Task>& tasks() const { return tasks_; }
  const std::vector<DataItem>& data() const { return data_; }
  const Task& task(TaskId id) const { return tasks_.at(id); }

  /// Throws PlanError unless: ids and ranks are in range, each item has
  /// exactly one producer and it runs where the item lives, there is no cycle,
  /// every dependency precedes its dependent, and no edge joins two local
  /// tasks on different ranks (data crosses ranks only inside collectives).
  void validate() const;

  /// Producer of each item (valid after validate()).
  TaskId producer(DataId id) const;

  /// Peak bytes rank `rank` holds when the plan runs one task at a time in
  /// order, reserving outputs and scratch at start and releasing each item
  /// after its last consumer: the least budget under which the plan can run.
  std::uint64_t sequential_peak(int rank) const;

  std::string to_json() const;
  std::string to_dot() const;

 private:
  int ranks_;
  std::vector<Task> tasks_;
  std::vector<DataItem> data_;
  std::vector<TaskId> producer_;  // per item; kNoTask until produced
};

}  // namespace cinesched
