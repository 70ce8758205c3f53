#include "composite/buffer_pool.hpp"

#include <algorithm>

namespace cinesched {
namespace {

// Below this, malloc serves from its heap without fresh pages anyway.
constexpr std::size_t kSmallBytes = std::size_t(64) << 10;

std::size_t bytes_of(const WordBuffer& b) { return b.capacity() * sizeof(std::uint32_t); }

}  // namespace

BufferPool& BufferPool::instance() {
  static BufferPool pool;
  return pool;
}

WordBuffer BufferPool::take(std::size_t words) {
  WordBuffer out;
  {
    std::lock_guard lock(mutex_);
    // Best fit: the smallest kept buffer that holds `words`.
    auto best = free_.end();
    for (auto it = free_.begin(); it != free_.end(); ++it) {
      if (it->capacity() >= words && (best == free_.end() || it->capacity() < best->capacity())) {
        best = it;
      }
    }
    if (best != free_.end()) {
      out = std::move(*best);
      kept_bytes_ -= bytes_of(out);
      free_.erase(best);
    }
  }
  out.resize(words);
  return out;
}

void BufferPool::give(WordBuffer buffer) {
  if (bytes_of(buffer) < kSmallBytes) return;
  std::lock_guard lock(mutex_);
  kept_bytes_ += bytes_of(buffer);
  free_.push_back(std::move(buffer));
  trim_locked();
}

void BufferPool::set_limit(std::size_t bytes) {
  std::lock_guard lock(mutex_);
  limit_bytes_ = bytes;
  trim_locked();
}

void PooledBuffer::release() noexcept {
  try {
    BufferPool::instance().give(std::move(words_));
  } catch (...) {
    // Keeping a buffer is an optimisation; if that fails it is simply freed.
  }
  words_ = WordBuffer();
}

void BufferPool::trim_locked() {
  // Drop the smallest buffers first: large ones are the costly ones to map.
  std::sort(free_.begin(), free_.end(),
            [](const WordBuffer& a, const WordBuffer& b) { return a.capacity() > b.capacity(); });
  while (kept_bytes_ > limit_bytes_ && !free_.empty()) {
    kept_bytes_ -= bytes_of(free_.back());
    free_.pop_back();
  }
}

}  // namespace cinesched
