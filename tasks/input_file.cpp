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

// nlohmann's DOM built through its SAX interface, with every object's keys
// kept to find one given twice. (json::parse with a callback would do it,
// but runs some 60 times slower than without: 50 s for a 40 MB trace.)
class DomWithoutDuplicateKeys {
 public:
  using json = nlohmann::json;

  DomWithoutDuplicateKeys(json& root, const std::string& name) : root_(root), name_(name) {}

  bool null() { return put(nullptr); }
  bool boolean(bool v) { return put(v); }
  bool number_integer(json::number_integer_t v) { return put(v); }
  bool number_unsigned(json::number_unsigned_t v) { return put(v); }
  bool number_float(json::number_float_t v, const std::string&) { return put(v); }
  bool string(std::string& v) { return put(std::move(v)); }
  bool binary(json::binary_t& v) { return put(json::binary(std::move(v))); }
  bool start_object(std::size_t) { return open(json::object(), false); }
  bool start_array(std::size_t) { return open(json::array(), true); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }

  bool key(std::string& k) {
    Frame& f = frames_[depth_ - 1];
    if (!f.keys.insert(k).second) {
      throw InputFileError(
          fmt::format("{}: {}: the key '{}' is given twice", name_, where(depth_ - 1), k));
    }
    f.key = k;
    slot_ = &(*f.value)[k];
    return true;
  }

  template <class Exception>
  bool parse_error(std::size_t, const std::string&, const Exception& e) {
    throw e;  // as json::parse throws it
  }

 private:
  struct Frame {
    json* value = nullptr;
    bool array = false;
    std::size_t index = 0;  // arrays: elements so far
    std::string key;        // objects: the key whose value is being read
    std::unordered_set<std::string> keys;
  };

  // Where the next value goes: the root, the key just read, or the array's end.
  json* place(json&& v) {
    if (depth_ == 0) {
      root_ = std::move(v);
      return &root_;
    }
    Frame& f = frames_[depth_ - 1];
    if (!f.array) {
      *slot_ = std::move(v);
      return slot_;
    }
    ++f.index;
    f.value->push_back(std::move(v));
    return &f.value->back();
  }

  template <class V>
  bool put(V&& v) {
    place(json(std::forward<V>(v)));
    return true;
  }

  bool open(json&& empty, bool array) {
    json* value = place(std::move(empty));
    if (frames_.size() == depth_) frames_.emplace_back();
    Frame& f = frames_[depth_++];
    f.value = value;
    f.array = array;
    f.index = 0;
    f.keys.clear();
    return true;
  }

  bool close() {
    --depth_;
    return true;
  }

  // "phases[1]" for the object at frames_[last]: the path to it, or "the
  // top level". An array's index counts the element being read.
  std::string where(std::size_t last) const {
    std::string path;
    for (std::size_t d = 0; d < last; ++d) {
      const Frame& f = frames_[d];
      if (f.array)
        path += "[" + std::to_string(f.index - 1) + "]";
      else
        path += (path.empty() ? "" : ".") + f.key;
    }
    return path.empty() ? "the top level" : path;
  }

  json& root_;
  const std::string& name_;
  std::vector<Frame> frames_;  // kept and reused as the depth goes up and down
  std::size_t depth_ = 0;
  json* slot_ = nullptr;
};

}  // namespace

nlohmann::json parse_json_input(std::string_view text, const std::string& name) {
  nlohmann::json root;
  DomWithoutDuplicateKeys dom(root, name);
  nlohmann::json::sax_parse(text.begin(), text.end(), &dom);
  return root;
}

}  // namespace cinesched
