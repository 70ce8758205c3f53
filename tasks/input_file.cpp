#include "tasks/input_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <unordered_set>
#include <vector>

#include "runtime/memory_budget.hpp"

namespace cinesched {
namespace {

[[noreturn]] void refuse(const std::filesystem::path& path, const std::string& why) {
  throw InputFileError("'" + path.string() + "' " + why);
}

std::string too_large(std::uint64_t bytes, std::uint64_t max_bytes, bool at_least) {
  return fmt::format("holds {}{}, more than the {} an input file of its kind may hold",
                     at_least ? "over " : "", format_bytes(bytes), format_bytes(max_bytes));
}

class File {
 public:
  explicit File(int fd) : fd_(fd) {}
  ~File() {
    if (fd_ >= 0) ::close(fd_);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  int fd() const { return fd_; }

 private:
  int fd_;
};

// What kind of file `mode` is, when it cannot be read as an input.
std::string not_a_file(mode_t mode) {
  if (S_ISDIR(mode)) return "is a directory, not a file";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "is a device, not a file";
  if (S_ISSOCK(mode)) return "is a socket, not a file";
  if (!S_ISREG(mode) && !S_ISFIFO(mode)) return "is not a regular file";
  return {};
}

}  // namespace

std::string read_input_file(const std::filesystem::path& path, std::uint64_t max_bytes) {
  // Looked at before it is opened: opening a device may do something.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    refuse(path, std::string("cannot be read: ") + std::strerror(errno));
  if (std::string why = not_a_file(st.st_mode); !why.empty()) refuse(path, why);
  if (S_ISREG(st.st_mode) && std::uint64_t(st.st_size) > max_bytes)
    refuse(path, too_large(std::uint64_t(st.st_size), max_bytes, false));
  const File file(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY));
  if (file.fd() < 0) refuse(path, std::string("cannot be read: ") + std::strerror(errno));
  // The file opened may not be the one looked at.
  if (::fstat(file.fd(), &st) != 0)
    refuse(path, std::string("cannot be read: ") + std::strerror(errno));
  if (std::string why = not_a_file(st.st_mode); !why.empty()) refuse(path, why);
  std::string text;
  if (S_ISREG(st.st_mode)) {
    if (std::uint64_t(st.st_size) > max_bytes)
      refuse(path, too_large(std::uint64_t(st.st_size), max_bytes, false));
    text.reserve(std::size_t(st.st_size));
  }
  char buffer[1 << 16];
  while (true) {
    const ssize_t n = ::read(file.fd(), buffer, sizeof buffer);
    if (n < 0) {
      if (errno == EINTR) continue;
      refuse(path, std::string("cannot be read: ") + std::strerror(errno));
    }
    if (n == 0) break;
    // A pipe (or a file that grows while read) is stopped at the limit.
    if (text.size() + std::size_t(n) > max_bytes)
      refuse(path, too_large(max_bytes, max_bytes, true));
    text.append(buffer, std::size_t(n));
  }
  return text;
}

namespace {

// The objects and arrays open while JSON is parsed, outermost first: each
// object's keys so far, each array's count of elements so far. Frames are
// kept and reused as the depth goes up and down.
class KeyTracker {
 public:
  explicit KeyTracker(const std::string& name) : name_(name) {}

  bool operator()(int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        open(event == E::array_start);
        break;
      case E::key: {
        Frame& f = frames_[depth_ - 1];
        f.key = parsed.get_ref<const std::string&>();
        if (!f.keys.insert(f.key).second) {
          throw InputFileError(
              fmt::format("{}: {}: the key '{}' is given twice", name_, where(depth_ - 1), f.key));
        }
        break;
      }
      case E::object_end:
      case E::array_end:
        --depth_;
        element_done();
        break;
      case E::value:
        element_done();
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool array = false;
    std::size_t index = 0;  // arrays: elements so far
    std::string key;        // objects: the key whose value is being read
    std::unordered_set<std::string> keys;
  };

  void open(bool array) {
    if (frames_.size() == depth_) frames_.emplace_back();
    Frame& f = frames_[depth_++];
    f.array = array;
    f.index = 0;
    f.keys.clear();
  }

  void element_done() {
    if (depth_ > 0 && frames_[depth_ - 1].array) ++frames_[depth_ - 1].index;
  }

  // "phases[1]" for the object at frames_[last]: the path to it, or "the top level".
  std::string where(std::size_t last) const {
    std::string path;
    for (std::size_t d = 0; d < last; ++d) {
      const Frame& f = frames_[d];
      if (f.array)
        path += "[" + std::to_string(f.index) + "]";
      else
        path += (path.empty() ? "" : ".") + f.key;
    }
    return path.empty() ? "the top level" : path;
  }

  const std::string& name_;
  std::vector<Frame> frames_;
  std::size_t depth_ = 0;
};

}  // namespace

nlohmann::json parse_json_input(std::string_view text, const std::string& name) {
  KeyTracker tracker(name);
  return nlohmann::json::parse(
      text.begin(), text.end(),
      [&tracker](int depth, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
        return tracker(depth, event, parsed);
      });
}

}  // namespace cinesched
