#pragma once
/// @brief touch_heap_pages: map a run's memory before the run, not during it.
///
/// On virtual machines the first write to a page costs from one to tens of
/// microseconds (the hypervisor backs it), more than compositing the page.
/// A run that holds a batch of fresh images pays that inside its render and
/// composite tasks, and only in its first time step, which makes one cold
/// run rank the policies differently from every later step. Touching the
/// run's peak bytes once, up front, moves that one-time cost into setup,
/// where it is reported apart.
///
/// This helps only in a process whose heap keeps freed memory for reuse
/// (glibc: M_TRIM_THRESHOLD and M_MMAP_THRESHOLD raised, one arena, as
/// tools/main.cpp sets them); otherwise the pages go back to the kernel when
/// freed. So it is the CLI's, handed to run_job as RunOptions::touch_memory.
/// The function itself changes no allocator setting.
#include <cstdint>

#include "session/run_job.hpp"

namespace cinesched {

/// Allocates `bytes` from the heap in chunks of 8 MiB, writes one word per
/// page, and frees it all again: a TouchMemory.
FirstTouch touch_heap_pages(std::uint64_t bytes);

}  // namespace cinesched
