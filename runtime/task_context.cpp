#include "runtime/task_context.hpp"

#include <fmt/format.h>
#include <algorithm>

namespace cinesched {

void DataStore::set(DataId id, std::shared_ptr<void> value, std::uint64_t bytes) {
  erase(id);
  values_.at(id) = std::move(value);
  bytes_[id] = bytes;
  std::uint64_t live = live_ += bytes;
  std::uint64_t peak = peak_;
  while (live > peak && !peak_.compare_exchange_weak(peak, live)) {
  }
}

void DataStore::erase(DataId id) {
  values_.at(id).reset();
  live_ -= bytes_[id];
  bytes_[id] = 0;
}

TaskContext::TaskContext(const Plan& plan, TaskId id, const Comm& comm, DataStore& store,
                         int worker)
    : plan_(plan), id_(id), comm_(comm), store_(store), worker_(worker) {}

std::vector<DataId> TaskContext::local_inputs() const {
  std::vector<DataId> ids;
  for (DataId in : task().inputs) {
    if (plan_.data()[in].rank == rank()) ids.push_back(in);
  }
  return ids;
}

std::vector<DataId> TaskContext::local_outputs() const {
  std::vector<DataId> ids;
  for (DataId out : task().outputs) {
    if (plan_.data()[out].rank == rank()) ids.push_back(out);
  }
  return ids;
}

void TaskContext::check_output(DataId id, std::uint64_t bytes) const {
  const auto& outs = task().outputs;
  if (std::find(outs.begin(), outs.end(), id) == outs.end() || plan_.data().at(id).rank != rank()) {
    throw std::logic_error(fmt::format(
        "task '{}' wrote item {} that is not one of its outputs here", task().name, id));
  }
  const DataItem& item = plan_.data()[id];
  if (bytes > item.bytes) {
    throw std::logic_error(
        fmt::format("task '{}' produced {} bytes for item '{}' but the plan reserved {}: "
                    "accounting must be exact",
                    task().name, bytes, item.name, item.bytes));
  }
}

}  // namespace cinesched
