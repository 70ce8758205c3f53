#include "tools/first_touch.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <new>
#include <vector>

namespace cinesched {

FirstTouch touch_heap_pages(std::uint64_t bytes) {
  constexpr std::uint64_t chunk_bytes = 8u << 20;
  const auto start = std::chrono::steady_clock::now();
  const std::uint64_t page = std::uint64_t(sysconf(_SC_PAGESIZE));
  std::vector<void*> chunks;
  chunks.reserve(bytes / chunk_bytes + 1);
  for (std::uint64_t done = 0; done < bytes; done += chunk_bytes) {
    const std::uint64_t size = std::min(chunk_bytes, bytes - done);
    void* chunk = std::malloc(size);
    if (!chunk) {
      for (void* c : chunks) std::free(c);
      throw std::bad_alloc();
    }
    // volatile: the stores must happen although nothing reads them.
    auto* words = static_cast<volatile char*>(chunk);
    for (std::uint64_t at = 0; at < size; at += page) words[at] = 0;
    chunks.push_back(chunk);
  }
  // Newest first, so that each free merges into the top of the heap.
  for (auto it = chunks.rbegin(); it != chunks.rend(); ++it) std::free(*it);
  return {bytes, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()};
}

}  // namespace cinesched
