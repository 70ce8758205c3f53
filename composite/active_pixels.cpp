#include "composite/active_pixels.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

namespace cinesched {
namespace {

constexpr std::uint32_t kRawMarker = kRawMessageMarker;
constexpr std::size_t kHeaderWords = 2;
constexpr std::size_t kBlock = 64;
// Only +inf is background: -inf is a (degenerate) nearest fragment and is sent.
constexpr float kInf = std::numeric_limits<float>::infinity();

// First index in [i, n) whose background-ness differs from `background`.
// Sub-images are mostly long runs, so whole blocks are tested with a
// vectorised count and only the block holding the change is scanned.
std::size_t run_end(const float* depth, std::size_t i, std::size_t n, bool background) {
  while (i + kBlock <= n) {
    int differ = 0;
#pragma omp simd reduction(+ : differ)
    for (std::size_t j = i; j < i + kBlock; ++j) {
      differ += int((depth[j] == kInf) != background);
    }
    if (differ != 0) break;
    i += kBlock;
  }
  while (i < n && (depth[i] == kInf) == background) ++i;
  return i;
}

struct ActiveSpan {
  std::size_t segment;
  std::size_t begin;
  std::size_t count;
};

// Walks the concatenation of destination segments in increasing position.
class DstCursor {
 public:
  explicit DstCursor(std::span<const PixelSegmentRef> dst) : dst_(dst) {}

  void skip(std::size_t n) {
    while (n > 0) {
      settle();
      const std::size_t step = std::min(n, dst_[seg_].count - off_);
      off_ += step;
      n -= step;
    }
  }

  // Composites `n` pixels of src (plane stride `stride`) at the cursor.
  void composite(PixelsCRef src, std::size_t n, int planes, bool ties) {
    apply(n, [&](PixelsRef d, std::size_t step) {
      composite_into(d, src, step, planes, ties);
      src.depth += step;
      src.payload += step;
    });
  }

  // Copies `n` pixels of src to the cursor.
  void copy(PixelsCRef src, std::size_t n, int planes) {
    apply(n, [&](PixelsRef d, std::size_t step) {
      copy_pixels(d, src, step, planes);
      src.depth += step;
      src.payload += step;
    });
  }

  // Composites `n` pixels of src over those of under to the cursor.
  void composite_over(PixelsCRef under, PixelsCRef src, std::size_t n, int planes, bool ties) {
    apply(n, [&](PixelsRef d, std::size_t step) {
      cinesched::composite_over(d, under, src, step, planes, ties);
      under.depth += step;
      under.payload += step;
      src.depth += step;
      src.payload += step;
    });
  }

  // Makes `n` pixels at the cursor background.
  void fill(std::size_t n, int planes) {
    apply(n, [&](PixelsRef d, std::size_t step) { fill_background(d, step, planes); });
  }

 private:
  // Calls fn(destination pixels, count) over the next `n` pixels.
  template <class Fn>
  void apply(std::size_t n, Fn fn) {
    while (n > 0) {
      settle();
      const PixelSegmentRef& s = dst_[seg_];
      const std::size_t step = std::min(n, s.count - off_);
      fn(PixelsRef{s.pixels.depth + off_, s.pixels.payload + off_, s.pixels.plane_stride}, step);
      off_ += step;
      n -= step;
    }
  }

  void settle() {
    while (seg_ < dst_.size() && off_ == dst_[seg_].count) {
      ++seg_;
      off_ = 0;
    }
    if (seg_ == dst_.size()) throw std::runtime_error("active-pixel message longer than target");
  }

  std::span<const PixelSegmentRef> dst_;
  std::size_t seg_ = 0;
  std::size_t off_ = 0;
};

// Walks the concatenation of read-only segments in increasing position.
class SrcCursor {
 public:
  explicit SrcCursor(std::span<const PixelSegment> src) : src_(src) {}

  // Calls fn(pixels, count) over the next `n` pixels, pixels.depth null
  // where a segment has none (background).
  template <class Fn>
  void take(std::size_t n, Fn fn) {
    while (n > 0) {
      while (seg_ < src_.size() && off_ == src_[seg_].count) {
        ++seg_;
        off_ = 0;
      }
      if (seg_ == src_.size()) throw std::runtime_error("active-pixel message longer than under");
      const PixelSegment& s = src_[seg_];
      const std::size_t step = std::min(n, s.count - off_);
      fn(s.pixels.depth == nullptr
             ? PixelsCRef{}
             : PixelsCRef{s.pixels.depth + off_, s.pixels.payload + off_, s.pixels.plane_stride},
         step);
      off_ += step;
      n -= step;
    }
  }

 private:
  std::span<const PixelSegment> src_;
  std::size_t seg_ = 0;
  std::size_t off_ = 0;
};

std::size_t total_count(std::span<const PixelSegmentRef> dst) {
  std::size_t n = 0;
  for (const auto& s : dst) n += s.count;
  return n;
}

[[noreturn]] void malformed(const std::string& why) {
  throw std::runtime_error("malformed active-pixel message: " + why);
}

}  // namespace

std::size_t max_encoded_words(std::size_t pixels, int planes) {
  return kHeaderWords + std::size_t(1 + planes) * pixels;
}

bool all_active(std::span<const PixelSegment> src) {
  for (const PixelSegment& s : src) {
    if (s.pixels.depth == nullptr && s.count > 0) return false;
    if (run_end(s.pixels.depth, 0, s.count, false) != s.count) return false;
  }
  return true;
}

void encode_active_pixels(std::span<const PixelSegment> src, int planes, WordBuffer& out) {
  // Kept per thread instead of regrown for every message; composite callers
  // encode at most one chunk message at a time, which bounds them.
  thread_local std::vector<std::uint32_t> runs;
  thread_local std::vector<ActiveSpan> spans;
  runs.clear();
  spans.clear();
  std::size_t total = 0;
  std::size_t active = 0;
  std::size_t bg = 0;
  std::size_t act = 0;
  bool in_active = false;
  for (std::size_t s = 0; s < src.size(); ++s) {
    const float* depth = src[s].pixels.depth;
    const std::size_t n = src[s].count;
    total += n;
    if (depth == nullptr) {  // known background: a run, nothing read
      if (in_active && n > 0) {
        runs.push_back(std::uint32_t(bg));
        runs.push_back(std::uint32_t(act));
        bg = act = 0;
        in_active = false;
      }
      bg += n;
      continue;
    }
    std::size_t i = 0;
    while (i < n) {
      const std::size_t j = run_end(depth, i, n, !in_active);
      if (in_active) {
        spans.push_back({s, i, j - i});
        act += j - i;
        active += j - i;
      } else {
        bg += j - i;
      }
      i = j;
      if (i < n) {
        // A background run after an active one closes the pair.
        if (in_active) {
          runs.push_back(std::uint32_t(bg));
          runs.push_back(std::uint32_t(act));
          bg = act = 0;
        }
        in_active = !in_active;
      }
    }
  }
  if (bg != 0 || act != 0) {
    runs.push_back(std::uint32_t(bg));
    runs.push_back(std::uint32_t(act));
  }
  if (total >= kRawMarker) throw std::length_error("active-pixel message over 2^32 pixels");

  const std::size_t rle_words = kHeaderWords + runs.size() + std::size_t(1 + planes) * active;
  const std::size_t raw_words = max_encoded_words(total, planes);
  if (rle_words < raw_words) {
    out.resize(rle_words);
    out[0] = std::uint32_t(runs.size() / 2);
    out[1] = std::uint32_t(active);
    std::memcpy(out.data() + kHeaderWords, runs.data(), runs.size() * sizeof(std::uint32_t));
    std::uint32_t* depth_out = out.data() + kHeaderWords + runs.size();
    std::size_t at = 0;
    for (const ActiveSpan& sp : spans) {
      const PixelsCRef& p = src[sp.segment].pixels;
      std::memcpy(depth_out + at, p.depth + sp.begin, sp.count * sizeof(float));
      for (int k = 0; k < planes; ++k) {
        std::memcpy(depth_out + (k + 1) * active + at, p.payload + k * p.plane_stride + sp.begin,
                    sp.count * sizeof(std::uint32_t));
      }
      at += sp.count;
    }
    return;
  }
  out.resize(raw_words);
  out[0] = kRawMarker;
  out[1] = std::uint32_t(total);
  std::uint32_t* depth_out = out.data() + kHeaderWords;
  std::size_t at = 0;
  for (const PixelSegment& seg : src) {
    if (seg.pixels.depth == nullptr) {
      std::fill_n(depth_out + at, seg.count, std::bit_cast<std::uint32_t>(kInf));
      for (int k = 0; k < planes; ++k) std::fill_n(depth_out + (k + 1) * total + at, seg.count, 0u);
      at += seg.count;
      continue;
    }
    std::memcpy(depth_out + at, seg.pixels.depth, seg.count * sizeof(float));
    for (int k = 0; k < planes; ++k) {
      std::memcpy(depth_out + (k + 1) * total + at,
                  seg.pixels.payload + k * seg.pixels.plane_stride,
                  seg.count * sizeof(std::uint32_t));
    }
    at += seg.count;
  }
}

namespace {

// Walks a message over `dst`: background(cursor, n) for each background run,
// active(cursor, pixels, n) for each run of active pixels (and the whole of
// a raw message); throws on a malformed one.
template <class Background, class Active>
void walk_message(std::span<const std::uint32_t> message, std::span<const PixelSegmentRef> dst,
                  int planes, Background background, Active active_run) {
  if (message.size() < kHeaderWords) malformed("shorter than its header");
  const std::size_t expected = total_count(dst);
  DstCursor cursor(dst);
  if (message[0] == kRawMarker) {
    const std::size_t count = message[1];
    if (count != expected) malformed("raw pixel count differs from the target's");
    if (message.size() != max_encoded_words(count, planes)) malformed("raw size");
    const std::uint32_t* base = message.data() + kHeaderWords;
    active_run(cursor, PixelsCRef{reinterpret_cast<const float*>(base), base + count, count},
               count);
    return;
  }
  const std::size_t pairs = message[0];
  const std::size_t active = message[1];
  if (message.size() != kHeaderWords + 2 * pairs + std::size_t(1 + planes) * active) {
    malformed("size does not match its header");
  }
  const std::uint32_t* runs = message.data() + kHeaderWords;
  const std::uint32_t* base = runs + 2 * pairs;
  std::size_t covered = 0;
  std::size_t taken = 0;
  for (std::size_t r = 0; r < pairs; ++r) {
    const std::size_t bg = runs[2 * r];
    const std::size_t act = runs[2 * r + 1];
    covered += bg + act;
    if (covered > expected || taken + act > active) malformed("runs exceed the target");
    background(cursor, bg);
    // Payload planes of the active pixels are `active` words apart.
    active_run(
        cursor,
        PixelsCRef{reinterpret_cast<const float*>(base) + taken, base + active + taken, active},
        act);
    taken += act;
  }
  if (covered != expected || taken != active) malformed("runs do not cover the target");
}

}  // namespace

std::vector<std::pair<std::size_t, std::size_t>> active_runs(std::span<const std::uint32_t> message,
                                                             std::size_t merge_gap) {
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  if (message.size() < kHeaderWords) malformed("shorter than its header");
  if (message[0] == kRawMarker) {
    if (message[1] > 0) runs.emplace_back(0, message[1]);
    return runs;
  }
  const std::size_t pairs = message[0];
  if (message.size() < kHeaderWords + 2 * pairs) malformed("size does not match its header");
  std::size_t at = 0;
  for (std::size_t r = 0; r < pairs; ++r) {
    at += message[kHeaderWords + 2 * r];
    const std::size_t n = message[kHeaderWords + 2 * r + 1];
    if (n == 0) continue;
    if (!runs.empty() && at - runs.back().second < merge_gap) {
      runs.back().second = at + n;
    } else {
      runs.emplace_back(at, at + n);
    }
    at += n;
  }
  return runs;
}

void composite_active_pixels(std::span<const std::uint32_t> message,
                             std::span<const PixelSegmentRef> dst, int planes, bool src_wins_ties) {
  walk_message(
      message, dst, planes, [](DstCursor& c, std::size_t n) { c.skip(n); },
      [&](DstCursor& c, PixelsCRef src, std::size_t n) {
        c.composite(src, n, planes, src_wins_ties);
      });
}

void composite_active_pixels_over(std::span<const std::uint32_t> message,
                                  std::span<const PixelSegment> under,
                                  std::span<const PixelSegmentRef> dst, int planes,
                                  bool src_wins_ties) {
  SrcCursor below(under);
  walk_message(
      message, dst, planes,
      [&](DstCursor& c, std::size_t n) {
        below.take(n, [&](PixelsCRef u, std::size_t step) {
          if (u.depth == nullptr) {
            c.fill(step, planes);
          } else {
            c.copy(u, step, planes);
          }
        });
      },
      [&](DstCursor& c, PixelsCRef src, std::size_t n) {
        below.take(n, [&](PixelsCRef u, std::size_t step) {
          if (u.depth == nullptr) {
            c.copy(src, step, planes);
          } else {
            c.composite_over(u, src, step, planes, src_wins_ties);
          }
          src.depth += step;
          src.payload += step;
        });
      });
}

void decode_active_pixels(std::span<const std::uint32_t> message,
                          std::span<const PixelSegmentRef> dst, int planes) {
  walk_message(
      message, dst, planes, [&](DstCursor& c, std::size_t n) { c.fill(n, planes); },
      [&](DstCursor& c, PixelsCRef src, std::size_t n) { c.copy(src, n, planes); });
}

}  // namespace cinesched
