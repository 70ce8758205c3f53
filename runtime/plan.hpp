#pragma once
/// @brief Plan: a validated DAG of tasks over sized data items.
///
/// A Plan says what runs where and what it needs, never how: the real
/// Executor and a simulated one run the same Plan. Tasks are kept in
/// insertion order, which is the plan's sequential order: every dependency
/// comes earlier, collectives run in this order on every rank, and the memory
/// budget admits tasks in this order (see runtime/scheduler.hpp). As tasks
/// are added the Plan indexes each rank's share of them (RankShare), so work
/// per rank follows what runs there, not the size of the whole plan.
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

#include <cinesched/runtime/error.hpp>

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
  std::string kind;        // what body runs it ("render", "composite", ...)
  std::string name;        // unique, for messages and traces ("R(2,17)")
  int rank = kCollective;  // one rank, or kCollective
  std::vector<DataId> inputs;
  std::vector<DataId> outputs;
  std::vector<TaskId> after;        // ordering edges that carry no data
  std::uint64_t scratch_bytes = 0;  // per participating rank, held while running
  int priority = 0;                 // among ready local tasks, higher first
  std::vector<std::int64_t> args;   // opaque to the runtime: what the body works on

  bool collective() const { return rank == kCollective; }
  bool runs_on(int r) const { return collective() || rank == r; }
};

/// What a collective touches on one rank: an item it reads or writes there,
/// or a local task there that it runs after.
struct CollectiveRef {
  enum class Kind : std::uint8_t { input, output, after };
  std::uint32_t collective;  // index in Plan::collectives()
  Kind kind;
  std::uint32_t id;  // DataId for input and output, TaskId for after
};

/// One rank's share of a plan. The Plan keeps it up to date as tasks are
/// added, so a rank's Scheduler and sequential peak cost what runs on that
/// rank rather than the whole plan, which matters at thousands of ranks.
struct RankShare {
  std::vector<TaskId> local_tasks;             // placed on the rank, plan order
  std::vector<CollectiveRef> collective_refs;  // by collective; per one, as it lists them
  std::uint32_t items = 0;                     // items living on the rank
};

/// Thrown by Plan::validate; the message names the offending task. Local
/// (runtime/error.hpp): a plan the executor refuses is its caller's input.
class PlanError : public std::runtime_error, public BadInput {
 public:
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
  /// exactly one producer, added before it, that runs where the item lives,
  /// there is no cycle, every dependency precedes its dependent, and no edge
  /// joins two local tasks on different ranks (data crosses ranks only inside
  /// collectives).
  void validate() const;

  /// Producer of each item (valid after validate()).
  TaskId producer(DataId id) const;
  /// How many tasks read item `id`.
  std::uint32_t consumers(DataId id) const { return consumers_.at(id); }

  /// Peak bytes rank `rank` holds when the plan runs one task at a time in
  /// order, reserving outputs and scratch at start and releasing each item
  /// after its last consumer: the least budget under which the plan can run.
  /// Costs the rank's share: its tasks, their items there, every collective.
  std::uint64_t sequential_peak(int rank) const;
  /// sequential_peak of every rank, in rank order.
  std::vector<std::uint64_t> sequential_peaks() const;

  // The index of each rank's share, for a plan that validates.
  const RankShare& share(int rank) const { return shares_.at(rank); }
  /// Collective tasks in plan order.
  const std::vector<TaskId>& collectives() const { return collectives_; }
  /// `after` edges from a collective to an earlier collective: the refs that
  /// every rank shares, ordered by collective.
  const std::vector<CollectiveRef>& collective_links() const { return collective_links_; }
  /// Index of task `id` in its rank's share().local_tasks, or in collectives().
  std::uint32_t position(TaskId id) const { return position_[id]; }
  /// Index of item `id` among the items of its rank, below share(rank).items.
  std::uint32_t item_position(DataId id) const { return item_position_[id]; }

  std::string to_json() const;
  std::string to_dot() const;

 private:
  void index(TaskId id, const Task& task);

  int ranks_;
  std::vector<Task> tasks_;
  std::vector<DataItem> data_;
  std::vector<TaskId> producer_;          // per item; kNoTask until produced
  std::vector<std::uint32_t> consumers_;  // per item
  // Derived as items and tasks are added; entries that would need an id or
  // rank out of range are left out, and validate() rejects such plans.
  std::vector<RankShare> shares_;                // per rank
  std::vector<TaskId> collectives_;              // plan order
  std::vector<CollectiveRef> collective_links_;  // collective after collective
  std::vector<std::uint32_t> position_;          // per task
  std::vector<std::uint32_t> item_position_;     // per item
};

}  // namespace cinesched
