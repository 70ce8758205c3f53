#pragma once
/// @brief simulate: runs a Plan in virtual time under the Executor's rules.
///
/// Per rank, a Scheduler admits tasks in plan order under the memory budget;
/// `threads` workers take the highest-priority ready local task whenever
/// one is free, and one communication thread runs the collectives in plan
/// order. A collective starts when every rank's communication thread has
/// reached it and it is ready there, and then occupies each rank for that
/// rank's cost (at full speed). No images, no MPI: costs come from a CostSource, so a plan
/// of any policy and rank count can be timed on one core. Deterministic:
/// the same inputs give the same result and the same observer calls.
///
/// Observers see every task on every rank it runs on, with virtual seconds
/// (a TraceRecorder then writes the run with write_chrome_trace(path)). A
/// collective's start is when it starts on all ranks; a rank's wait for the
/// others before that is not part of the task (it does no work, though it
/// polls: SimulatedMachine::waiting_collective_threads).
///
/// Example:
///   TraceRecorder trace;
///   SimulatedMachine machine{.threads = 2, .memory_budget = parse_bytes("1GiB")};
///   SimulationResult r = simulate(plan, costs, machine, {&trace});
///   double renders = r.ranks[0].busy_seconds["render"];
///   trace.write_chrome_trace("simulated.json");
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "runtime/cost_source.hpp"
#include "runtime/memory_budget.hpp"
#include "runtime/observer.hpp"
#include "runtime/plan.hpp"

namespace cinesched {

/// Every rank alike: worker threads, memory budget and cores per rank.
struct SimulatedMachine {
  int threads = 1;
  std::uint64_t memory_budget = kUnlimitedBytes;
  /// Cores a rank's threads share; 0 = every thread has a core of its own.
  /// With more threads busy than cores, a rank's tasks progress at
  /// cores / busy threads of their speed (processor sharing), a running
  /// collective counting as `collective_threads` busy threads (it waits for
  /// messages part of the time) and progressing at the same share: a
  /// collective's cost is its work with the rank to itself.
  double cores_per_rank = 0;
  double collective_threads = 1;
  /// Busy threads a communication thread counts as while it waits in a
  /// collective for the other ranks to arrive: MPI polls there, so the wait
  /// takes a share of the core from the local tasks beside it, but it makes
  /// no progress. 0: a wait takes no core.
  double waiting_collective_threads = 0;
};

/// What one rank did in a simulated run.
struct SimulatedRank {
  double seconds = 0;  // when its last task ended
  std::uint64_t peak_reserved_bytes = 0;
  /// Seconds its workers and communication thread spent in tasks, by kind.
  std::map<std::string, double, std::less<>> busy_seconds;
};

struct SimulationResult {
  double seconds = 0;  // makespan: when the last task on any rank ended
  std::vector<SimulatedRank> ranks;
};

/// Throws PlanError if the plan is invalid, BudgetError if it cannot fit on
/// some rank (as Executor::run does), std::invalid_argument for fewer than
/// one thread or a cost that is negative or not finite.
SimulationResult simulate(const Plan& plan, const CostSource& costs,
                          const SimulatedMachine& machine, std::vector<Observer*> observers = {});

}  // namespace cinesched
