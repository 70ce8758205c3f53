#include "tasks/image_codecs.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace cinesched {
namespace {

constexpr const char* kModule = "libcinesched_codecs.so";
constexpr const char* kEntry = "cinesched_image_codecs_v1";

const ImageCodecs* load() {
  std::vector<std::string> tried;
  if (const char* path = std::getenv("CINESCHED_CODECS"); path && *path) tried.push_back(path);
  tried.push_back(kModule);
  tried.push_back(CINESCHED_CODECS_BUILD_PATH);
  std::string why;
  for (const std::string& path : tried) {
    // Never unloaded: images may be written until the process ends.
    void* module = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (module == nullptr) {
      why += "\n  " + path + ": " + dlerror();
      continue;
    }
    auto entry = reinterpret_cast<const ImageCodecs* (*)()>(dlsym(module, kEntry));
    if (entry != nullptr) return entry();
    why += "\n  " + path + ": no " + kEntry;
  }
  throw std::runtime_error(std::string("cannot load the image codecs (") + kModule +
                           "); set CINESCHED_CODECS to its path. Tried:" + why);
}

}  // namespace

const ImageCodecs& image_codecs() {
  static std::once_flag once;
  static const ImageCodecs* codecs = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    try {
      codecs = load();
    } catch (const std::exception& e) {
      failure = e.what();
    }
  });
  if (codecs == nullptr) throw std::runtime_error(failure);
  return *codecs;
}

}  // namespace cinesched
