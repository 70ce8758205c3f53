#include "tasks/image_pool.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "runtime/error.hpp"
#include "runtime/memory_budget.hpp"

namespace cinesched {

Image ImagePool::take(ImageType type, int width, int height) {
  const std::size_t need = image_bytes(type, width, height);
  Image image;
  {
    std::lock_guard lock(mutex_);
    // The smallest free image that is large enough: images of one step
    // share a size, so this is nearly always an exact fit.
    auto best = free_.end();
    for (auto it = free_.begin(); it != free_.end(); ++it) {
      if (it->capacity_bytes() >= need &&
          (best == free_.end() || it->capacity_bytes() < best->capacity_bytes()))
        best = it;
    }
    if (best != free_.end()) {
      kept_bytes_ -= best->capacity_bytes();
      image = std::move(*best);
      free_.erase(best);
    }
  }
  try {
    image.reset(type, width, height);
  } catch (const std::bad_alloc&) {
    throw OutOfMemory(fmt::format("out of memory allocating {} for a {}x{} {} image",
                                  format_bytes(need), width, height, to_string(type)));
  }
  return image;
}

std::shared_ptr<Image> ImagePool::share(Image image) {
  return std::shared_ptr<Image>(new Image(std::move(image)), [this](Image* p) {
    give(std::move(*p));
    delete p;
  });
}

void ImagePool::give(Image image) {
  const std::size_t bytes = image.capacity_bytes();
  std::lock_guard lock(mutex_);
  if (bytes == 0 || kept_bytes_ + bytes > limit_bytes_) return;  // freed on return
  kept_bytes_ += bytes;
  free_.push_back(std::move(image));
}

void ImagePool::set_limit(std::size_t bytes) {
  std::lock_guard lock(mutex_);
  limit_bytes_ = bytes;
  while (kept_bytes_ > limit_bytes_ && !free_.empty()) {
    kept_bytes_ -= free_.back().capacity_bytes();
    free_.pop_back();
  }
}

std::size_t ImagePool::kept_bytes() const {
  std::lock_guard lock(mutex_);
  return kept_bytes_;
}

}  // namespace cinesched
