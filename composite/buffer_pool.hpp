#pragma once
/// @brief A process-wide cache of message and strip buffers reused across composites.
///
/// Freshly mapped pages cost a page fault each, and under virtualisation a
/// fault costs more than copying the page: allocating every message anew made
/// a 1024^2 batch composite several times slower than its copies. Buffers go
/// back here as soon as a phase is done with them, so later phases and later
/// calls reuse pages that are already mapped.
#include <cstddef>
#include <mutex>
#include <vector>

#include "composite/active_pixels.hpp"

namespace cinesched {

class BufferPool {
 public:
  static BufferPool& instance();

  /// A buffer of `words` words, contents unspecified.
  WordBuffer take(std::size_t words);
  /// Returns a buffer; kept if the pool stays within its limit.
  void give(WordBuffer buffer);
  /// Sets the bytes kept between uses (0 keeps nothing) and trims to it.
  void set_limit(std::size_t bytes);

 private:
  void trim_locked();

  std::mutex mutex_;
  std::vector<WordBuffer> free_;
  std::size_t kept_bytes_ = 0;
  std::size_t limit_bytes_ = std::size_t(256) << 20;
};

/// A buffer from the pool that goes back to it when destroyed or replaced.
class PooledBuffer {
 public:
  PooledBuffer() = default;
  explicit PooledBuffer(std::size_t words) : words_(BufferPool::instance().take(words)) {}
  PooledBuffer(PooledBuffer&&) noexcept = default;
  PooledBuffer& operator=(PooledBuffer&& other) noexcept {
    release();
    words_ = std::move(other.words_);
    other.words_ = WordBuffer();
    return *this;
  }
  ~PooledBuffer() { release(); }

  WordBuffer& words() { return words_; }
  const WordBuffer& words() const { return words_; }

 private:
  void release() noexcept;

  WordBuffer words_;
};

}  // namespace cinesched
