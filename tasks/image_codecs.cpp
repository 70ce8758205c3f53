#include "tasks/image_codecs.hpp"

#include <dlfcn.h>
#include <link.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace cinesched {
namespace {

constexpr const char* kModule = "libcinesched_codecs.so";
constexpr const char* kEntry = "cinesched_image_codecs_v2";

// The directory of the file this code was linked into: libcinesched.so for
// a host, or the program itself when it links the folder libraries
// statically (the CLI, the tests). Never a path fixed at build time, so
// that a moved prefix finds its own module and an installed copy never
// one of a build tree.
std::filesystem::path loader_directory() {
  Dl_info info{};
  link_map* map = nullptr;
  if (dladdr1(reinterpret_cast<const void*>(&loader_directory), &info,
              reinterpret_cast<void**>(&map), RTLD_DL_LINKMAP) != 0 &&
      map != nullptr && map->l_name != nullptr && map->l_name[0] != '\0') {
    return std::filesystem::weakly_canonical(map->l_name).parent_path();
  }
  // The main program's link map has no name.
  return std::filesystem::canonical("/proc/self/exe").parent_path();
}

const ImageCodecs* load() {
  std::vector<std::string> tried;
  if (const char* path = std::getenv("CINESCHED_CODECS"); path && *path) {
    tried.push_back(path);
  } else {
    // Beside the library (prefix/lib, build/lib), or for a program in
    // prefix/bin or build/<folder>, in ../lib.
    const std::filesystem::path dir = loader_directory();
    tried.push_back((dir / kModule).string());
    tried.push_back((dir.parent_path() / "lib" / kModule).string());
  }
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
