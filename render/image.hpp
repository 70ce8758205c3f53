#pragma once
/// @brief Image: a sub-image or final image as planes of 32-bit values.
///
/// Header-only, so that the compositor uses it without linking the renderer.
///
/// Plane 0 is always depth (float, distance along the primary ray; +inf marks
/// background so compositing and run-length encoding can skip it). The payload
/// planes follow, each one 32-bit word per pixel, stored plane after plane
/// (structure of arrays) so that one vectorised kernel composites any type:
///   static:     color  (RGBA8 packed, R in the low byte)         -> 32 bits saved
///   explorable: scalar (float), normal_u, normal_v (float, octahedral
///               encoding of the unit normal, see render/normal_encoding.hpp)
///               -> with depth, 128 bits per pixel
#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <new>
#include <span>
#include <stdexcept>
#include <string_view>
#include <utility>
#include <vector>

namespace cinesched {

/// Allocator whose resize() leaves new elements uninitialised: message and
/// strip buffers, and images a composite overwrites (Image::for_overwrite()),
/// are always overwritten, and zeroing them first would cost one more pass
/// over memory than the composite itself needs.
template <class T>
struct UninitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() = default;
  template <class U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

enum class ImageType { static_color, explorable };

/// "static" or "explorable": the spelling used by the CLI, run.json and data.csv.
inline std::string_view to_string(ImageType type) {
  return type == ImageType::static_color ? "static" : "explorable";
}
/// Number of 32-bit payload planes after depth: 1 for static, 3 for explorable.
inline int payload_planes(ImageType type) { return type == ImageType::static_color ? 1 : 3; }
/// Bytes an image of this type and size occupies in memory (depth + payload).
inline std::size_t image_bytes(ImageType type, int width, int height) {
  return std::size_t(width) * std::size_t(height) * sizeof(float) * (1 + payload_planes(type));
}

inline constexpr float kBackgroundDepth = std::numeric_limits<float>::infinity();

/// Pixels [x0, x1) x [y0, y1).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  bool contains(const PixelRect& r) const {
    return r.empty() || (x0 <= r.x0 && r.x1 <= x1 && y0 <= r.y0 && r.y1 <= y1);
  }
  /// Its pixels' indices in an image `width` wide, row after row: the
  /// smallest [first, last) holding them all; (0, 0) if empty.
  std::pair<std::size_t, std::size_t> span(int width) const {
    if (empty()) return {0, 0};
    return {std::size_t(y0) * width + x0, std::size_t(y1 - 1) * width + x1};
  }
  friend bool operator==(const PixelRect&, const PixelRect&) = default;
};

/// Most bands Image::drawn() holds: a fixed array, so that knowing where an
/// image was drawn costs no memory beyond its planes (which the budget counts).
inline constexpr int kMaxDrawnBands = 64;

/// The bands (at most kMaxDrawnBands, in row order) that hold every pixel
/// of rows [0, x0.size()) whose row y has columns [x0[y], x1[y]) (empty
/// where x1[y] <= x0[y]): consecutive rows in groups of
/// ceil(rows / kMaxDrawnBands), each group one band over the union of its
/// rows' columns and the rows from its first to its last non-empty one.
/// Groups with the same columns that touch are one band.
inline std::vector<PixelRect> bands_of_rows(std::span<const int> x0, std::span<const int> x1) {
  std::vector<PixelRect> bands;
  const int rows = int(std::min(x0.size(), x1.size()));
  const int group = std::max(1, (rows + kMaxDrawnBands - 1) / kMaxDrawnBands);
  for (int g = 0; g < rows; g += group) {
    PixelRect band{std::numeric_limits<int>::max(), -1, std::numeric_limits<int>::min(), -1};
    for (int y = g; y < std::min(rows, g + group); ++y) {
      if (x1[y] <= x0[y]) continue;
      if (band.y0 < 0) band.y0 = y;
      band.y1 = y + 1;
      band.x0 = std::min(band.x0, x0[y]);
      band.x1 = std::max(band.x1, x1[y]);
    }
    if (band.y0 < 0) continue;
    if (!bands.empty() && bands.back().y1 == band.y0 && bands.back().x0 == band.x0 &&
        bands.back().x1 == band.x1) {
      bands.back().y1 = band.y1;
    } else {
      bands.push_back(band);
    }
  }
  return bands;
}

/// Lends the memory an image's planes lie in (a node-shared arena,
/// composite/shared_arena.hpp) and takes it back when the image lets go.
class ImageBlockLender {
 public:
  virtual void give_back(void* block) noexcept = 0;

 protected:
  ~ImageBlockLender() = default;
};

/// An image also knows a rectangle outside which every pixel is background
/// (written()), so that reset() clears only what was written: a rank renders
/// its block's footprint, often a small part of the frame or none of it, and
/// clearing the whole frame again for every image cost more than tracing a
/// footprint (1.4 ms for a static 1024^2 image). Within it, drawn() is a
/// finer bound: bands of rows, each with the columns where its rows'
/// non-background pixels lie, which is what compositing reads and sends (a
/// footprint's rectangle spans whole rows of the frame where the silhouette
/// covers a part of each). Writing through depth() or plane() widens both to
/// the whole image; only a writer that knows where it wrote narrows them
/// (background_outside()). Its planes lie in memory of its own or in a
/// block an ImageBlockLender lent it (for_overwrite_in()).
class Image {
 public:
  Image() = default;
  /// An image of background pixels: depth +inf, payload 0.
  Image(ImageType type, int width, int height) {
    shape(type, width, height);
    allocate();
    fill_background();
  }

  /// An image of this shape whose pixels are unspecified (its memory is not
  /// written, so not even mapped yet), for a writer that overwrites every
  /// pixel: written() and drawn() are the whole image.
  static Image for_overwrite(ImageType type, int width, int height) {
    Image out;
    out.shape(type, width, height);
    out.allocate();
    out.background_outside(out.whole());
    return out;
  }
  /// The same in `block` (at least image_bytes(), 64-byte aligned), which
  /// `lender` takes back when the image lets go of it (also on a reset() to
  /// a larger shape, which allocates its own memory).
  static Image for_overwrite_in(ImageType type, int width, int height, void* block,
                                std::size_t bytes, ImageBlockLender& lender) {
    Image out;
    out.shape(type, width, height);
    out.block_ = static_cast<std::byte*>(block);
    out.capacity_ = bytes;
    out.lender_ = &lender;
    out.background_outside(out.whole());
    return out;
  }

  /// A copy owns its memory, wherever the original's lies.
  Image(const Image& other)
      : type_(other.type_), width_(other.width_), height_(other.height_), pixels_(other.pixels_) {
    allocate();
    std::copy_n(other.block_, bytes(), block_);
    written_ = other.written_;
    drawn_ = other.drawn_;
    drawn_count_ = other.drawn_count_;
  }
  Image(Image&& other) noexcept { swap(other); }
  Image& operator=(Image other) noexcept {
    swap(other);
    return *this;
  }
  ~Image() { free(); }

  ImageType type() const { return type_; }
  int width() const { return width_; }
  int height() const { return height_; }
  std::size_t pixels() const { return pixels_; }
  int planes() const { return payload_planes(type_); }
  std::size_t bytes() const { return image_bytes(type_, width_, height_); }
  /// Turns this image into a background image of the given shape, reusing
  /// its memory where it is large enough (see tasks/image_pool.hpp). An image
  /// of the same shape has only its written() rectangle cleared.
  void reset(ImageType type, int width, int height) {
    if (type == type_ && width == width_ && height == height_) {
      for (const PixelRect& band : drawn()) clear(band);
    } else {
      const std::size_t have = capacity_;
      shape(type, width, height);
      if (bytes() > have) {
        free();
        allocate();
      }
      fill_background();
    }
    written_ = {};
    drawn_count_ = 0;
  }
  /// The block its planes lie in: image_bytes() long, depth first, then each
  /// payload plane, pixels() words apart.
  const void* block() const { return block_; }
  /// Makes the pixels of `r` (clipped to the image) background. written() is
  /// unchanged: it is a bound, not the exact set.
  void clear(PixelRect r) {
    r = {std::max(r.x0, 0), std::max(r.y0, 0), std::min(r.x1, width_), std::min(r.y1, height_)};
    if (r.empty()) return;
    const std::size_t n = std::size_t(r.x1 - r.x0);
    for (int y = r.y0; y < r.y1; ++y) {
      const std::size_t first = std::size_t(y) * width_ + r.x0;
      std::fill_n(depth_data() + first, n, kBackgroundDepth);
      for (int k = 0; k < planes(); ++k)
        std::fill_n(payload_data() + (k * pixels() + first), n, 0u);
    }
  }
  /// A rectangle outside which every pixel is background.
  PixelRect written() const { return written_; }
  /// written() as pixel indices in row order: [first, last) holds every
  /// pixel that is not background; (0, 0) if none is.
  std::pair<std::size_t, std::size_t> written_span() const { return written_.span(width_); }
  /// For a writer that knows it wrote only inside `r` since the image was
  /// last background outside it, e.g. after reset() or clear(written()).
  /// Narrowing it wrongly leaves stale pixels in the next reset() image.
  void background_outside(PixelRect r) {
    written_ = r;
    drawn_count_ = 0;
    if (!r.empty()) drawn_[drawn_count_++] = r;
  }
  /// The same, and every pixel inside `r` but outside `bands` is background
  /// too. Bands lie inside `r`, in row order without sharing a row, at most
  /// kMaxDrawnBands of them (bands_of_rows() makes such); empty ones are
  /// dropped. Throws std::invalid_argument otherwise.
  void background_outside(PixelRect r, std::span<const PixelRect> bands) {
    std::array<PixelRect, kMaxDrawnBands> kept;
    std::size_t n = 0;
    int below = std::numeric_limits<int>::min();
    for (const PixelRect& band : bands) {
      if (band.empty()) continue;
      if (n == kept.size() || !r.contains(band) || band.y0 < below) {
        throw std::invalid_argument(
            "Image::background_outside: bands must lie inside the rectangle, in row order "
            "without sharing a row, at most kMaxDrawnBands");
      }
      below = band.y1;
      kept[n++] = band;
    }
    written_ = r;
    drawn_ = kept;
    drawn_count_ = n;
  }
  /// Bands of rows in row order, not sharing a row, inside written(): every
  /// pixel outside them is background. Empty if all is background.
  std::span<const PixelRect> drawn() const { return {drawn_.data(), drawn_count_}; }
  /// Pixels inside drawn().
  std::size_t drawn_pixels() const {
    std::size_t n = 0;
    for (const PixelRect& b : drawn()) n += std::size_t(b.x1 - b.x0) * std::size_t(b.y1 - b.y0);
    return n;
  }
  /// Bytes its planes have room for.
  std::size_t capacity_bytes() const { return capacity_; }

  /// Writable planes: written() and drawn() become the whole image.
  std::span<float> depth() {
    background_outside(whole());
    return {depth_data(), pixels_};
  }
  std::span<const float> depth() const { return {depth_data(), pixels_}; }
  /// Payload plane k (0-based, after depth).
  std::span<std::uint32_t> plane(int k) {
    background_outside(whole());
    return {payload_data() + std::size_t(k) * pixels_, pixels_};
  }
  std::span<const std::uint32_t> plane(int k) const {
    return {payload_data() + std::size_t(k) * pixels_, pixels_};
  }

  /// Pixel (x, y) of a static image, row 0 at the top: its colour as
  /// {R, G, B, A} bytes (plane 0 holds them packed, R in the low byte).
  std::array<std::uint8_t, 4> rgba(int x, int y) const {
    const std::uint32_t c = plane(0)[std::size_t(y) * width_ + x];
    return {std::uint8_t(c), std::uint8_t(c >> 8), std::uint8_t(c >> 16), std::uint8_t(c >> 24)};
  }
  /// A static image's colours, 4 bytes per pixel (R, G, B, A) row after row
  /// from the top: what PNG writers and image viewers take.
  std::vector<std::uint8_t> rgba() const {
    const std::span<const std::uint32_t> colour = plane(0);
    std::vector<std::uint8_t> bytes(4 * colour.size());
    for (std::size_t i = 0; i < colour.size(); ++i)
      for (int c = 0; c < 4; ++c) bytes[4 * i + c] = std::uint8_t(colour[i] >> (8 * c));
    return bytes;
  }
  /// Pixel (x, y) of an explorable image: its scalar (0 on background).
  float scalar(int x, int y) const {
    return std::bit_cast<float>(plane(0)[std::size_t(y) * width_ + x]);
  }

  /// Same type, size and pixels (written() is a bound, not content).
  friend bool operator==(const Image& a, const Image& b) {
    if (a.type_ != b.type_ || a.width_ != b.width_ || a.height_ != b.height_) return false;
    const std::size_t words = a.pixels_ * std::size_t(a.planes());
    return std::equal(a.depth_data(), a.depth_data() + a.pixels_, b.depth_data()) &&
           std::equal(a.payload_data(), a.payload_data() + words, b.payload_data());
  }

 private:
  PixelRect whole() const { return {0, 0, width_, height_}; }
  void shape(ImageType type, int width, int height) {
    type_ = type;
    width_ = width;
    height_ = height;
    pixels_ = std::size_t(width) * std::size_t(height);
  }
  float* depth_data() const { return reinterpret_cast<float*>(block_); }
  std::uint32_t* payload_data() const {
    return reinterpret_cast<std::uint32_t*>(block_ + pixels_ * sizeof(float));
  }
  void fill_background() {
    std::fill_n(depth_data(), pixels_, kBackgroundDepth);
    std::fill_n(payload_data(), pixels_ * std::size_t(planes()), 0u);
  }
  // Memory of its own, not written (see for_overwrite()).
  void allocate() {
    capacity_ = bytes();
    block_ =
        capacity_ == 0 ? nullptr : static_cast<std::byte*>(::operator new(capacity_, kAlignment));
    lender_ = nullptr;
  }
  void free() noexcept {
    if (block_ != nullptr && lender_ != nullptr) {
      lender_->give_back(block_);
    } else if (block_ != nullptr) {
      ::operator delete(block_, kAlignment);
    }
    block_ = nullptr;
    capacity_ = 0;
    lender_ = nullptr;
  }
  void swap(Image& o) noexcept {
    std::swap(type_, o.type_);
    std::swap(width_, o.width_);
    std::swap(height_, o.height_);
    std::swap(pixels_, o.pixels_);
    std::swap(block_, o.block_);
    std::swap(capacity_, o.capacity_);
    std::swap(lender_, o.lender_);
    std::swap(written_, o.written_);
    std::swap(drawn_, o.drawn_);
    std::swap(drawn_count_, o.drawn_count_);
  }

  static constexpr std::align_val_t kAlignment{64};
  ImageType type_ = ImageType::static_color;
  int width_ = 0;
  int height_ = 0;
  std::size_t pixels_ = 0;
  std::byte* block_ = nullptr;          // depth, then planes() * pixels() payload words
  std::size_t capacity_ = 0;            // bytes
  ImageBlockLender* lender_ = nullptr;  // null: block_ is its own
  PixelRect written_;                   // empty: all background
  std::array<PixelRect, kMaxDrawnBands> drawn_{};
  std::size_t drawn_count_ = 0;
};

}  // namespace cinesched
