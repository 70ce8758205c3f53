#include "tasks/resume.hpp"

#include <fmt/format.h>

#include <libdeflate.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "tasks/cinema_database.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/image_codecs.hpp"

namespace cinesched {
namespace fs = std::filesystem;
namespace {

// The CRC-32 of the file's contents in hex (libdeflate's, at memory speed),
// or why it could not be read (a key no other run's matches unless the file
// is as unreadable then). With the size beside it in the key, an edit that
// keeps both size and modification time is missed with odds of 2^-32: a
// resume key, not a defence against a crafted file.
std::string file_crc32(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "unreadable";
  std::vector<char> buffer(1 << 20);
  std::uint32_t crc = 0;
  while (in) {
    in.read(buffer.data(), std::streamsize(buffer.size()));
    if (in.gcount() > 0) crc = libdeflate_crc32(crc, buffer.data(), std::size_t(in.gcount()));
  }
  if (!in.eof()) return "unreadable";
  return fmt::format("{:08x}", crc);
}

}  // namespace

std::string resume_job(const Job& job) {
  nlohmann::json key = {{"workload", to_string(job.workload)},
                        {"cells", job.cells},
                        {"camera", std::string(to_string(job.camera))},
                        {"images", job.camera_set_size()},
                        {"type", std::string(to_string(job.type))},
                        {"width", job.width},
                        {"height", job.height}};
  if (job.type == ImageType::static_color) {
    // Kept images must be coloured as the ones still to render.
    const JobColouring& c = job.colouring;
    key["colouring"] = !c.by_scalar ? nlohmann::json("flat")
                                    : nlohmann::json{{"map", std::string(to_string(c.map))},
                                                     {"range", c.range ? nlohmann::json(*c.range)
                                                                       : nlohmann::json("auto")}};
  }
  if (job.workload.kind == WorkloadKind::mesh) {
    // The same path may name a different mesh by the time a run resumes,
    // and an edit may keep its size and modification time: its contents decide.
    std::error_code ec;
    const fs::path mesh = fs::absolute(job.workload.mesh_path, ec);
    key["mesh_path"] = mesh.string();
    if (!job.workload.colour_by.empty()) key["colour_by"] = job.workload.colour_by;
    key["mesh_bytes"] = fs::file_size(mesh, ec);
    key["mesh_crc32"] = file_crc32(mesh);
  }
  return key.dump();
}

ResumePoint find_resume_point(const Job& job, const fs::path& db) {
  ResumePoint point;
  const std::string key = resume_job(job);
  const int n = job.camera_set_size();
  if (!sealed_job(db).empty() &&
      nlohmann::json::parse(sealed_job(db)) == nlohmann::json::parse(key)) {
    point.complete = true;
    point.notes.push_back(fmt::format("'{}' already holds this job's {} images", db.string(), n));
    return point;
  }
  point.staged = find_interrupted(db, key);
  int kept = 0, dropped = 0;
  for (int v = 0; v < n; ++v) {
    const fs::path file =
        point.staged.empty() ? fs::path() : point.staged / image_file_name(v, job.type);
    bool whole = false;
    if (!file.empty() && fs::is_regular_file(fs::symlink_status(file))) {
      try {
        const Image image = image_codecs().read_image(file, job.type);
        whole = image.width() == job.width && image.height() == job.height;
      } catch (const std::exception&) {
        whole = false;
      }
      if (!whole) {
        fs::remove(file);  // inside our own staging directory
        ++dropped;
      }
    }
    if (whole) {
      ++kept;
    } else {
      point.missing.push_back(v);
    }
  }
  if (!point.staged.empty()) {
    point.notes.push_back(fmt::format(
        "resuming '{}': {} of {} images kept, {} to render{}", point.staged.string(), kept, n,
        point.missing.size(),
        dropped ? fmt::format(" ({} that did not read back whole removed)", dropped) : ""));
  } else {
    point.notes.push_back(
        fmt::format("nothing to resume beside '{}': rendering all {} images", db.string(), n));
  }
  if (point.missing.empty()) {
    // Killed while sealing, with every image written: the run still has to
    // write data.csv and run.json, which a run of one image does.
    point.missing.push_back(n - 1);
    point.notes.push_back("every image was there; the last is rendered again to seal the database");
  }
  return point;
}

Job job_for_views(const Job& job, const std::vector<int>& missing) {
  if (int(missing.size()) == job.camera_set_size()) return job;
  Job part = job;
  part.subset = ViewSubset{job.camera_set_size(), missing};
  part.images = int(missing.size());
  // Costs measured for the whole set do not index this one's images.
  part.measured.reset();
  return part;
}

}  // namespace cinesched
