#pragma once
/// @brief A cache of message and strip buffers reused across composites.
///
/// Freshly mapped pages cost a page fault each, and under virtualisation a
/// fault costs more than copying the page: allocating every message anew made
/// a 1024^2 batch composite several times slower than its copies. Buffers go
/// back here as soon as a phase is done with them, so later phases and later
/// calls reuse pages that are already mapped.
///
/// Receive buffers are kept apart from the others: the first time MPI writes
/// a page (Open MPI's shared-memory single copy, like registering memory with
/// a network) costs about as much as a fault, so receives reuse the pages
/// that received before.
#include <array>
#include <cstddef>
#include <mutex>
#include <vector>

#include "composite/active_pixels.hpp"

namespace cinesched {

/// What a pooled buffer is for; each use has its own free list.
enum class BufferUse { scratch, receive };

/// One per CompositeContext (composite/compositor.hpp): whoever composites
/// owns what is kept, and a memory budget can keep nothing.
class BufferPool {
 public:
  explicit BufferPool(std::size_t limit_bytes) : limit_bytes_(limit_bytes) {}
  BufferPool(const BufferPool&) = delete;
  BufferPool& operator=(const BufferPool&) = delete;

  /// A buffer of `words` words, contents unspecified.
  WordBuffer take(std::size_t words, BufferUse use = BufferUse::scratch);
  /// Returns a buffer; kept if the pool stays within its limit.
  void give(WordBuffer buffer, BufferUse use = BufferUse::scratch);
  /// Sets the bytes kept between uses (0 keeps nothing) and trims to it.
  void set_limit(std::size_t bytes);

 private:
  void trim_locked();

  std::mutex mutex_;
  std::array<std::vector<WordBuffer>, 2> free_;  // by BufferUse, ordered by size then address
  std::size_t kept_bytes_ = 0;
  std::size_t limit_bytes_;
};

/// A buffer from the pool that goes back to it when destroyed or replaced.
class PooledBuffer {
 public:
  PooledBuffer() = default;
  PooledBuffer(BufferPool& pool, std::size_t words, BufferUse use = BufferUse::scratch)
      : pool_(&pool), words_(pool.take(words, use)), use_(use) {}
  PooledBuffer(PooledBuffer&&) noexcept = default;
  PooledBuffer& operator=(PooledBuffer&& other) noexcept {
    release();
    pool_ = other.pool_;
    words_ = std::move(other.words_);
    use_ = other.use_;
    other.words_ = WordBuffer();
    return *this;
  }
  ~PooledBuffer() { release(); }

  WordBuffer& words() { return words_; }
  const WordBuffer& words() const { return words_; }

 private:
  void release() noexcept;

  BufferPool* pool_ = nullptr;
  WordBuffer words_;
  BufferUse use_ = BufferUse::scratch;
};

}  // namespace cinesched
