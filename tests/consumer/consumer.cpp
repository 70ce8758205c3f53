// A downstream project: finds an installed cinesched, includes the umbrella
// header as documented and plans a job.
#include <cinesched/cinesched.hpp>
#include <cstdio>

int main() {
  cinesched::Job job;
  job.images = 5;
  auto planned = cinesched::find_policy("no-gather").make_plan(job, 3);
  planned.plan.validate();
  std::printf("consumer planned %zu tasks\n", planned.plan.tasks().size());
  return planned.plan.tasks().size() == 5 * 3 + 1 + 3 ? 0 : 1;
}
