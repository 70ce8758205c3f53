// touch_heap_pages: a heap that keeps freed memory hands the touched pages to
// the next allocations, so they fault no more. This binary sets the heap
// policy the CLI sets (tools/main.cpp): it is its own host.
#include <gtest/gtest.h>
#include <malloc.h>
#include <sys/resource.h>

#include <climits>
#include <cstdint>
#include <vector>

#include "tools/first_touch.hpp"

namespace cinesched {
namespace {

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

TEST(FirstTouch, LaterAllocationsReuseTheTouchedPages) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, INT_MAX);
  mallopt(M_ARENA_MAX, 1);
  constexpr std::uint64_t kBytes = 64u << 20;
  const FirstTouch touched = touch_heap_pages(kBytes);
  EXPECT_EQ(touched.bytes, kBytes);
  EXPECT_GT(touched.seconds, 0.0);

  // Images of 2 MiB each, as a run would make them.
  const long before = minor_faults();
  std::vector<std::vector<float>> images;
  for (std::uint64_t made = 0; made + (2u << 20) <= kBytes - (4u << 20); made += 2u << 20) {
    images.emplace_back((2u << 20) / sizeof(float), 1.0f);
  }
  const long faults = minor_faults() - before;
  const long pages = long(kBytes / 4096);
  // Without the touch every page faults once (about 16000 here).
  EXPECT_LT(faults, pages / 20) << faults << " faults for " << images.size() << " images";
}

}  // namespace
}  // namespace cinesched
