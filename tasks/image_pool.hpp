#pragma once
/// @brief ImagePool: image memory a Session reuses from step to step.
///
/// Freed image memory goes back to the kernel (glibc maps large blocks
/// afresh), and on virtual machines a first touch of a page costs 1-20 us:
/// a step of 20 images at 512^2 faults in ~53 MiB. Tuning the heap with
/// mallopt would change the whole host process, so the Session recycles
/// its own images instead: a released sub-image or final image returns
/// here and the next render or composite takes it, already mapped.
/// Thread-safe.
#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "render/image.hpp"

namespace cinesched {

class ImagePool {
 public:
  /// Keeps at most `limit_bytes` of free images (0 keeps none).
  explicit ImagePool(std::size_t limit_bytes = 0) : limit_bytes_(limit_bytes) {}

  /// A background image of this shape, recycled if one is free.
  Image take(ImageType type, int width, int height);
  /// `image` shared, coming back to this pool when its last owner lets go;
  /// the pool must outlive it.
  std::shared_ptr<Image> share(Image image);
  /// Keeps `image`'s memory if there is room, frees it otherwise.
  void give(Image image);
  void set_limit(std::size_t bytes);
  std::size_t kept_bytes() const;

 private:
  mutable std::mutex mutex_;
  std::vector<Image> free_;
  std::size_t kept_bytes_ = 0;
  std::size_t limit_bytes_;
};

}  // namespace cinesched
