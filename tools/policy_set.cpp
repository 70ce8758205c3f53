#include "tools/policy_set.hpp"

#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include "runtime/atomic_file.hpp"
#include "tasks/resume.hpp"

namespace cinesched {
namespace {

// What the databases of `--policy all` depend on: the images' job and the
// policies, so that a staging directory of one policy's database for the
// same `--out` is never taken for it.
std::string policies_job(const Job& job, const std::vector<const Policy*>& chosen) {
  nlohmann::json key = nlohmann::json::parse(resume_job(job));
  for (const Policy* p : chosen) key["policies"].push_back(std::string(p->name));
  return key.dump();
}

}  // namespace

PolicySet stage_policy_set(const Comm& comm, const std::filesystem::path& out, const Job& job,
                           const std::vector<const Policy*>& chosen, bool resume) {
  PolicySet set{.out = out, .dir = out};
  std::string dir;
  all_or_none(comm, "staging the databases", [&] {
    if (comm.rank() != 0) return;
    const std::string key = policies_job(job, chosen);
    if (resume && !sealed_job(out).empty() &&
        nlohmann::json::parse(sealed_job(out)) == nlohmann::json::parse(key)) {
      spdlog::info("'{}' already holds this job's databases", out.string());
      set.complete = true;
      dir = out.string();
      return;
    }
    const std::filesystem::path adopt =
        resume ? find_interrupted(out, key) : std::filesystem::path();
    for (const std::string& action : recover_interrupted(out, adopt)) spdlog::info("{}", action);
    set.staging = std::make_unique<StagedDatabase>(out, key, adopt);
    dir = set.staging->dir().string();
    if (!adopt.empty()) {
      spdlog::info("resuming '{}'", adopt.string());
      const std::string images_job = resume_job(job);
      for (const Policy* p : chosen) {
        const std::filesystem::path db = set.staging->dir() / (std::string(p->name) + ".cdb");
        OutputLock lock(db);  // a killed run's lock file of ours goes with it
        for (const std::string& action :
             recover_interrupted(db, find_interrupted(db, images_job))) {
          spdlog::info("{}", action);
        }
      }
    }
  });
  const std::string flag = broadcast_string(comm, set.complete ? "complete" : "staged");
  set.complete = flag == "complete";
  set.dir = broadcast_string(comm, dir);
  return set;
}

void seal_policy_set(const Comm& comm, PolicySet& set, const std::string& speedup_csv) {
  all_or_none(comm, "sealing the databases", [&] {
    if (comm.rank() != 0) return;
    // Synced by the seal, with every file it lists.
    write_file_atomically(set.staging->dir() / "speedup.csv", speedup_csv, {.sync = Sync::later});
    set.staging->seal(SealedLayout::policies);
    set.staging.reset();
  });
}

}  // namespace cinesched
