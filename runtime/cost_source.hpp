#pragma once
/// @brief CostSource: how long each task of a plan takes, for the Simulator.
///
/// The simulator asks once per task and participating rank; a source may be
/// a model (policies' cost model), measured costs of a real run (a trace),
/// or a table in a test. It must answer the same for the same question, so
/// that a simulation is deterministic.
///
/// Example:
///   struct Fixed : CostSource {
///     double seconds(const Plan& plan, TaskId id, int) const override {
///       return plan.task(id).kind == "render" ? 0.2 : 0.05;
///     }
///   };
#include "runtime/plan.hpp"

namespace cinesched {

class CostSource {
 public:
  virtual ~CostSource() = default;
  /// Virtual seconds task `id` occupies rank `rank` (a worker for a local
  /// task, the communication thread for a collective): finite, >= 0.
  virtual double seconds(const Plan& plan, TaskId id, int rank) const = 0;
};

}  // namespace cinesched
