#include "runtime/error.hpp"

namespace cinesched {
namespace {

std::string describe(int rank, const std::string& task, const std::string& message) {
  std::string text = "rank " + std::to_string(rank);
  if (!task.empty()) text += ", task '" + task + "'";
  return text + ": " + message;
}

}  // namespace

std::string_view to_string(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::bad_input:
      return "bad_input";
    case ErrorKind::out_of_memory:
      return "out_of_memory";
    case ErrorKind::failed:
      break;
  }
  return "failed";
}

std::string error_text(const std::exception& e) {
  if (dynamic_cast<const std::bad_alloc*>(&e) && !dynamic_cast<const OutOfMemory*>(&e))
    return std::string("out of memory (") + e.what() + ")";
  return e.what();
}

ErrorKind kind_of(const std::exception& e) {
  if (const auto* agreed = dynamic_cast<const Error*>(&e)) return agreed->kind();
  if (dynamic_cast<const std::invalid_argument*>(&e) || dynamic_cast<const BadInput*>(&e))
    return ErrorKind::bad_input;
  if (dynamic_cast<const std::bad_alloc*>(&e)) return ErrorKind::out_of_memory;
  return ErrorKind::failed;
}

Error::Error(AgreedOnEveryRank, int rank, std::string task, std::string message, ErrorKind kind)
    : std::runtime_error(describe(rank, task, message)),
      rank_(rank),
      kind_(kind),
      task_(std::move(task)),
      message_(std::move(message)) {}

}  // namespace cinesched
