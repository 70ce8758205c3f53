#include "composite/buffer_pool.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <functional>

namespace cinesched {
namespace {

// Below this, malloc serves from its heap without fresh pages anyway.
constexpr std::size_t kSmallBytes = std::size_t(64) << 10;

std::size_t bytes_of(const WordBuffer& b) { return b.capacity() * sizeof(std::uint32_t); }

// Buffers come in powers of two: the messages of a phase (chunks, tail
// chunks, whole small images) then share a few sizes, and a buffer left by
// one phase serves the next instead of sitting unused while its pages are
// missed elsewhere.
std::size_t size_class(std::size_t words) { return std::bit_ceil(words); }

// Free lists stay in one order, by size then address, whatever order buffers
// come back in: the n-th take of a phase then gets the buffer the n-th take
// got last time. For receives that matters: a message of chunk n last time
// wrote about as far into it as this one will, so it lands on pages that
// have received before.
bool before(const WordBuffer& a, const WordBuffer& b) {
  if (a.capacity() != b.capacity()) return a.capacity() < b.capacity();
  return std::less<const std::uint32_t*>()(a.data(), b.data());
}

}  // namespace

WordBuffer BufferPool::take(std::size_t words, BufferUse use) {
  WordBuffer out;
  if (words * sizeof(std::uint32_t) < kSmallBytes) {
    out.resize(words);  // never kept: plain malloc
    return out;
  }
  const std::size_t want = size_class(words);
  bool keeping = false;
  {
    std::lock_guard lock(mutex_);
    keeping = limit_bytes_ > 0;
    // Best fit, at most one size up: a much larger buffer would be tied up
    // by a small message while a later large one misses.
    std::vector<WordBuffer>& list = free_[std::size_t(use)];
    const auto fit = std::find_if(list.begin(), list.end(),
                                  [&](const WordBuffer& b) { return b.capacity() >= words; });
    if (fit != list.end() && fit->capacity() <= 2 * want) {
      out = std::move(*fit);
      kept_bytes_ -= bytes_of(out);
      list.erase(fit);
    }
  }
  if (out.capacity() < words) {
    out.resize(want);
    // A buffer that will be kept is touched whole now, once: a message only
    // writes what it needs, and a later, longer one reusing the buffer would
    // otherwise fault on the rest page by page.
    if (keeping) std::memset(out.data(), 0, want * sizeof(std::uint32_t));
  }
  out.resize(words);
  return out;
}

void BufferPool::give(WordBuffer buffer, BufferUse use) {
  if (bytes_of(buffer) < kSmallBytes) return;
  std::lock_guard lock(mutex_);
  kept_bytes_ += bytes_of(buffer);
  std::vector<WordBuffer>& list = free_[std::size_t(use)];
  list.insert(std::upper_bound(list.begin(), list.end(), buffer, before), std::move(buffer));
  trim_locked();
}

void BufferPool::set_limit(std::size_t bytes) {
  std::lock_guard lock(mutex_);
  limit_bytes_ = bytes;
  trim_locked();
}

void PooledBuffer::release() noexcept {
  try {
    if (pool_) pool_->give(std::move(words_), use_);
  } catch (...) {
    // Keeping a buffer is an optimisation; if that fails it is simply freed.
  }
  words_ = WordBuffer();
}

void BufferPool::trim_locked() {
  // Drop the smallest buffers first (the front of a list): large ones are
  // the costly ones to map.
  while (kept_bytes_ > limit_bytes_) {
    std::vector<WordBuffer>* smallest = nullptr;
    for (std::vector<WordBuffer>& list : free_) {
      if (!list.empty() &&
          (smallest == nullptr || list.front().capacity() < smallest->front().capacity())) {
        smallest = &list;
      }
    }
    if (smallest == nullptr) break;
    kept_bytes_ -= bytes_of(smallest->front());
    smallest->erase(smallest->begin());
  }
}

}  // namespace cinesched
