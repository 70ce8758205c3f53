#include "runtime/error.hpp"

namespace cinesched {
namespace {

std::string describe(int rank, const std::string& task, const std::string& message) {
  std::string text = "rank " + std::to_string(rank);
  if (!task.empty()) text += ", task '" + task + "'";
  return text + ": " + message;
}

}  // namespace

std::string error_text(const std::exception& e) {
  if (dynamic_cast<const std::bad_alloc*>(&e) && !dynamic_cast<const OutOfMemory*>(&e))
    return std::string("out of memory (") + e.what() + ")";
  return e.what();
}

Error::Error(int rank, std::string task, std::string message, ErrorKind kind)
    : std::runtime_error(describe(rank, task, message)),
      rank_(rank),
      kind_(kind),
      task_(std::move(task)),
      message_(std::move(message)) {}

}  // namespace cinesched
