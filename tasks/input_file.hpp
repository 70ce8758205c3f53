#pragma once
/// @brief Input files read whole (a trace, a run.json, a config), refused
/// before they are read if they cannot be one, and JSON that names a key
/// given twice.
///
///   const nlohmann::json j =
///       parse_json_input(read_input_file(path, kMaxConfigFileBytes), path.string());
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

namespace cinesched {

/// The most a recorded run (a trace, a run.json, a synth-trace file) may
/// hold: nlohmann's tree of it takes several times that in memory.
inline constexpr std::uint64_t kMaxRecordedRunBytes = std::uint64_t(1) << 30;
/// The most a config or network file may hold.
inline constexpr std::uint64_t kMaxConfigFileBytes = std::uint64_t(1) << 20;

/// A file that cannot be an input (a device, too large, unreadable), or JSON
/// with a key given twice in one object; the message names the file.
class InputFileError : public std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// The whole of `path`. A regular file larger than `max_bytes` is refused
/// before a byte is read; a pipe is read until `max_bytes` is passed; a
/// directory, a device or a socket is refused as it is.
std::string read_input_file(const std::filesystem::path& path, std::uint64_t max_bytes);

/// `text` parsed as JSON, refusing an object that holds a key twice (which
/// nlohmann would silently give its last value): InputFileError naming
/// `name`, the key and where it is ("phases[1]"). Syntax errors are
/// nlohmann's parse_error, as json::parse throws them.
nlohmann::json parse_json_input(std::string_view text, const std::string& name);

}  // namespace cinesched
