#pragma once
/// @brief TaskContext: what a task body sees of the plan and its data.
#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/comm.hpp"
#include "runtime/plan.hpp"

namespace cinesched {

/// The values of one rank's data items. Slots are written once by their
/// producer and destroyed when the scheduler releases the item, so memory is
/// freed exactly when the budget gives it back.
class DataStore {
 public:
  explicit DataStore(std::size_t items) : values_(items), bytes_(items, 0) {}
  const std::shared_ptr<void>& value(DataId id) const { return values_.at(id); }
  /// Stores the value of `id`, which really occupies `bytes`.
  void set(DataId id, std::shared_ptr<void> value, std::uint64_t bytes);
  void erase(DataId id);
  /// Bytes held by values now, and at most so far: what the reservations
  /// are for, so live <= reserved at every moment.
  std::uint64_t live_bytes() const { return live_; }
  std::uint64_t peak_live_bytes() const { return peak_; }

 private:
  std::vector<std::shared_ptr<void>> values_;
  std::vector<std::uint64_t> bytes_;
  std::atomic<std::uint64_t> live_{0};
  std::atomic<std::uint64_t> peak_{0};
};

class TaskContext {
 public:
  TaskContext(const Plan& plan, TaskId id, const Comm& comm, DataStore& store, int worker);

  const Task& task() const { return plan_.task(id_); }
  TaskId id() const { return id_; }
  int rank() const { return comm_.rank(); }
  /// The executor's communicator (a duplicate of the caller's).
  const Comm& comm() const { return comm_; }
  int worker() const { return worker_; }
  const Plan& plan() const { return plan_; }

  /// This task's inputs / outputs that live on this rank, in task order.
  std::vector<DataId> local_inputs() const;
  std::vector<DataId> local_outputs() const;

  template <class T>
  T& get(DataId id) const {
    const auto& value = store_.value(id);
    if (!value) throw std::logic_error("item '" + plan_.data().at(id).name + "' holds no value");
    return *static_cast<T*>(value.get());
  }

  /// Stores the value of output `id`; `bytes` is what it really occupies and
  /// must not exceed what the plan declared (the reservation).
  template <class T>
  void put(DataId id, std::shared_ptr<T> value, std::uint64_t bytes) {
    check_output(id, bytes);
    store_.set(id, std::move(value), bytes);
  }

 private:
  void check_output(DataId id, std::uint64_t bytes) const;

  const Plan& plan_;
  TaskId id_;
  const Comm& comm_;
  DataStore& store_;
  int worker_;
};

}  // namespace cinesched
