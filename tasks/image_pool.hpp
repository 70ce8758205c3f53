#pragma once
/// @brief ImagePool: image memory a Session reuses from step to step.
///
/// Freed image memory goes back to the kernel (glibc maps large blocks
/// afresh), and on virtual machines a first touch of a page costs 1-20 us:
/// a step of 20 images at 512^2 faults in ~53 MiB. Tuning the heap with
/// mallopt would change the whole host process, so the Session recycles
/// its own images instead: a released sub-image or final image returns
/// here and the next render or composite takes it, already mapped.
/// With a node-shared arena (composite/shared_arena.hpp) attached, images
/// come from it first, so that composites of them run in place
/// (composite/shared_composite.hpp); from the heap once it is full.
/// Thread-safe.
#include <cstddef>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "render/image.hpp"

namespace cinesched {

class SharedArena;

class ImagePool {
 public:
  /// Keeps at most `limit_bytes` of free images (0 keeps none).
  explicit ImagePool(std::size_t limit_bytes = 0) : limit_bytes_(limit_bytes) {}

  /// A background image of this shape, recycled if one is free: one in the
  /// arena first, then a new one in it, then one on the heap.
  Image take(ImageType type, int width, int height);
  /// An image of this shape in the arena, pixels unspecified (a composite's
  /// output, which it overwrites), or nullopt if the arena has no room.
  std::optional<Image> take_shared(ImageType type, int width, int height);
  /// Takes images from `arena` (nullptr: none) from now on; frees every
  /// kept image of the arena before, which must outlive this pool's images.
  void use_arena(SharedArena* arena);
  /// `image` shared, coming back to this pool when its last owner lets go;
  /// the pool must outlive it.
  std::shared_ptr<Image> share(Image image);
  /// Keeps `image`'s memory if there is room, frees it otherwise.
  void give(Image image);
  void set_limit(std::size_t bytes);
  std::size_t kept_bytes() const;

 private:
  // The kept image best fitting `need` bytes, in the arena or not, removed.
  std::optional<Image> take_kept(std::size_t need, bool in_arena);

  mutable std::mutex mutex_;
  SharedArena* arena_ = nullptr;
  std::vector<Image> free_;
  std::size_t kept_bytes_ = 0;
  std::size_t limit_bytes_;
};

}  // namespace cinesched
