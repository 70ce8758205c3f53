#include "tasks/image_pool.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "composite/shared_arena.hpp"
#include "runtime/error.hpp"
#include "runtime/memory_budget.hpp"

namespace cinesched {

std::optional<Image> ImagePool::take_kept(std::size_t need, bool in_arena) {
  std::lock_guard lock(mutex_);
  // The smallest free image that is large enough: images of one step
  // share a size, so this is nearly always an exact fit.
  auto best = free_.end();
  for (auto it = free_.begin(); it != free_.end(); ++it) {
    if (it->capacity_bytes() < need) continue;
    if ((arena_ != nullptr && arena_->offset_of(*it).has_value()) != in_arena) continue;
    if (best == free_.end() || it->capacity_bytes() < best->capacity_bytes()) best = it;
  }
  if (best == free_.end()) return std::nullopt;
  kept_bytes_ -= best->capacity_bytes();
  Image image = std::move(*best);
  free_.erase(best);
  return image;
}

Image ImagePool::take(ImageType type, int width, int height) {
  const std::size_t need = image_bytes(type, width, height);
  std::optional<Image> image = take_kept(need, true);
  if (!image) image = take_shared(type, width, height);
  if (!image) image = take_kept(need, false);
  if (!image) image.emplace();
  try {
    image->reset(type, width, height);
  } catch (const std::bad_alloc&) {
    throw OutOfMemory(fmt::format("out of memory allocating {} for a {}x{} {} image",
                                  format_bytes(need), width, height, to_string(type)));
  }
  return std::move(*image);
}

std::optional<Image> ImagePool::take_shared(ImageType type, int width, int height) {
  if (std::optional<Image> kept = take_kept(image_bytes(type, width, height), true)) {
    if (kept->type() == type && kept->width() == width && kept->height() == height) return kept;
    kept->reset(type, width, height);  // fits its block: stays in the arena
    return kept;
  }
  SharedArena* arena = nullptr;
  {
    std::lock_guard lock(mutex_);
    arena = arena_;
  }
  return arena ? arena->try_take(type, width, height) : std::nullopt;
}

void ImagePool::use_arena(SharedArena* arena) {
  std::vector<Image> freed;  // destroyed outside the lock: they go back to the arena
  std::lock_guard lock(mutex_);
  if (arena_ != nullptr) {
    for (auto it = free_.begin(); it != free_.end();) {
      if (!arena_->offset_of(*it)) {
        ++it;
        continue;
      }
      kept_bytes_ -= it->capacity_bytes();
      freed.push_back(std::move(*it));
      it = free_.erase(it);
    }
  }
  arena_ = arena;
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
