// Fuzz target: the manifest (.cinesched-database) that marks a directory as a
// database this program wrote, as `render --out` reads it before replacing
// anything (tasks/database_directory.hpp). The input is the manifest of a
// directory that also holds the files of a small database. Whatever it says,
// the check returns a reason (never throws), and accepts only a manifest of
// this program's format that lists exactly the files present.
#include <fcntl.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>

#include "tasks/database_directory.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace cinesched {
namespace {

// What the directory holds besides the manifest (as a 4-image run's database).
const std::set<std::string> kFiles = {"data.csv",       "image_0000.png", "image_0001.png",
                                      "image_0002.png", "image_0003.png", "run.json"};

void write_file(const std::string& path, std::string_view bytes) { fuzz_write_file(path, bytes); }

// A private directory, removed at exit.
class Database {
 public:
  Database() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern =
        std::string(tmp && *tmp ? tmp : "/tmp") + "/cinesched-manifest-fuzz-XXXXXX";
    FUZZ_CHECK(::mkdtemp(pattern.data()) != nullptr, "cannot make a temporary directory");
    dir_ = pattern;
    for (const std::string& f : kFiles) write_file(dir_ + "/" + f, "");
  }
  ~Database() {
    for (const std::string& f : kFiles) ::unlink((dir_ + "/" + f).c_str());
    ::unlink(manifest().c_str());
    ::rmdir(dir_.c_str());
  }
  const std::string& dir() const { return dir_; }
  std::string manifest() const { return dir_ + "/" + kDatabaseManifest; }

 private:
  std::string dir_;
};

// True if `text` is a manifest that describes the directory exactly.
bool describes_the_directory(std::string_view text) {
  const auto j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("program") || j["program"] != "cinesched" ||
      !j.contains("format") || !j["format"].is_number_integer() || j["format"] != 1 ||
      !j.contains("files") || !j["files"].is_array()) {
    return false;
  }
  std::set<std::string> listed{kDatabaseManifest};
  for (const auto& f : j["files"]) {
    if (!f.is_string()) return false;
    listed.insert(f.get<std::string>());
  }
  std::set<std::string> present = kFiles;
  present.insert(kDatabaseManifest);
  return listed == present;
}

}  // namespace
}  // namespace cinesched

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cinesched;
  static const Database db;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  write_file(db.manifest(), text);
  // A throw here would be a bug: the check returns its reason.
  const std::string why = database_replace_problem(db.dir());
  FUZZ_CHECK(why.empty() == describes_the_directory(text),
             why.empty() ? "accepted a manifest that does not describe the directory"
                         : "refused a manifest that describes the directory");
  return 0;
}
