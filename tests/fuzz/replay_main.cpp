// The fuzz targets without libFuzzer: runs LLVMFuzzerTestOneInput once over
// every file of the directories (or the files) named on the command line, so
// that a build with any compiler (GCC in CI) keeps every input the fuzzer
// ever found as a regression test. A crash, a sanitizer report or an
// exception the target lets out ends the process, after the file's name.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

int run_one(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "fuzz replay: cannot read '%s'\n", file.c_str());
    return 1;
  }
  const std::vector<char> bytes{std::istreambuf_iterator<char>(in),
                                std::istreambuf_iterator<char>()};
  // Printed first: if the input crashes, the last line names it.
  std::fprintf(stderr, "fuzz replay: %s (%zu bytes)\n", file.c_str(), bytes.size());
  // A copy of exactly `size` bytes on the heap, as libFuzzer passes it, so
  // that AddressSanitizer sees a read one past the end.
  std::vector<std::uint8_t> copy(bytes.begin(), bytes.end());
  LLVMFuzzerTestOneInput(copy.data(), copy.size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DIR_OR_FILE...\n", argv[0]);
    return 2;
  }
  std::size_t inputs = 0;
  for (int a = 1; a < argc; ++a) {
    const std::filesystem::path arg = argv[a];
    std::error_code ec;
    if (std::filesystem::is_directory(arg, ec)) {
      // Sorted, so that two runs replay in the same order.
      std::vector<std::filesystem::path> files;
      for (const auto& e : std::filesystem::directory_iterator(arg)) {
        if (e.is_regular_file()) files.push_back(e.path());
      }
      std::sort(files.begin(), files.end());
      for (const auto& f : files) {
        if (run_one(f) != 0) return 1;
        ++inputs;
      }
    } else {
      if (run_one(arg) != 0) return 1;
      ++inputs;
    }
  }
  // An empty or misnamed corpus must not pass as a replayed one.
  if (inputs == 0) {
    std::fprintf(stderr, "fuzz replay: no input files in the arguments\n");
    return 1;
  }
  std::fprintf(stderr, "fuzz replay: %zu inputs, no crash\n", inputs);
  return 0;
}
