#include "composite/shared_arena.hpp"

#include <sys/mman.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <iterator>
#include <stdexcept>

#include "runtime/memory_budget.hpp"

namespace cinesched {
namespace {

constexpr std::size_t kBlockAlignment = 64;
// Rank 0's segment ends in room for the claim counter on a cache line of its own.
constexpr std::size_t kCacheLine = 64;
constexpr std::size_t kClaimsBytes = 2 * kCacheLine;
static_assert(std::atomic_ref<std::uint64_t>::is_always_lock_free,
              "the claim counter is shared by processes: it must be lock-free (address-free)");
static_assert(std::atomic_ref<std::uint64_t>::required_alignment <= kCacheLine);
// Left free beside the arena: Open MPI's own shared-memory transport keeps
// its segments in the same directory.
constexpr std::uint64_t kBackingMargin = std::uint64_t(16) << 20;

// Where Open MPI puts shared windows' backing files: its
// osc_sm_backing_directory, read through the MPI tool interface (which
// counts its own initialisations, so this leaves the host's use alone).
std::string backing_directory() {
  std::string directory = "/dev/shm";
  int provided = 0;
  if (MPI_T_init_thread(MPI_THREAD_SINGLE, &provided) != MPI_SUCCESS) return directory;
  int index = 0;
  if (MPI_T_cvar_get_index("osc_sm_backing_directory", &index) == MPI_SUCCESS) {
    MPI_T_cvar_handle handle;
    int count = 0;
    if (MPI_T_cvar_handle_alloc(index, nullptr, &handle, &count) == MPI_SUCCESS) {
      std::vector<char> text(std::size_t(std::max(count, 0)) + 1, '\0');
      if (MPI_T_cvar_read(handle, text.data()) == MPI_SUCCESS && text[0] != '\0') {
        directory = text.data();
      }
      MPI_T_cvar_handle_free(&handle);
    }
  }
  MPI_T_finalize();
  return directory;
}

// Bytes an unprivileged process can still write there; 0 if unknown.
std::uint64_t free_bytes(const std::string& directory) {
  struct statvfs fs {};
  if (statvfs(directory.c_str(), &fs) != 0) return 0;
  return std::uint64_t(fs.f_bavail) * std::uint64_t(fs.f_frsize);
}

std::size_t round_up(std::size_t bytes) {
  return (bytes + kBlockAlignment - 1) / kBlockAlignment * kBlockAlignment;
}

}  // namespace

std::unique_ptr<SharedArena> SharedArena::create(const Comm& comm, std::size_t bytes,
                                                 std::string* why) {
  MPI_Comm node = MPI_COMM_NULL;
  // Keyed by rank, so that a node communicator as large as `comm` numbers its
  // ranks as `comm` does.
  check_mpi(
      MPI_Comm_split_type(comm.handle(), MPI_COMM_TYPE_SHARED, comm.rank(), MPI_INFO_NULL, &node),
      "MPI_Comm_split_type");
  int on_node = 0;
  MPI_Comm_size(node, &on_node);
  // Every rank must see the same answer: with two nodes each node's
  // communicator is smaller than `comm` on all of them.
  if (on_node != comm.size()) {
    MPI_Comm_free(&node);
    if (why != nullptr) *why = "the ranks are on more than one node";
    return nullptr;
  }
  MPI_Comm_set_errhandler(node, MPI_ERRORS_RETURN);
  std::unique_ptr<SharedArena> arena(new SharedArena());
  arena->node_ = node;
  arena->bytes_ = bytes / kBlockAlignment * kBlockAlignment;
  // Open MPI fails (and its other ranks wait) where the backing directory is
  // too small, and a tmpfs that fills up later raises SIGBUS on a page's
  // first touch: ask first, on one rank, and agree.
  std::uint64_t room = 0;
  std::string directory;
  if (comm.rank() == 0) {
    directory = backing_directory();
    room = free_bytes(directory);
  }
  check_mpi(MPI_Bcast(&room, 1, MPI_UINT64_T, 0, node), "MPI_Bcast");
  const std::uint64_t page_bytes = std::uint64_t(sysconf(_SC_PAGESIZE));
  const std::uint64_t need =
      std::uint64_t(comm.size()) * ((arena->bytes_ + page_bytes - 1) / page_bytes * page_bytes) +
      kClaimsBytes;
  if (need + need / 8 + kBackingMargin > room) {
    if (why != nullptr && comm.rank() == 0) {
      *why = fmt::format("{} has no room for the arena: {} free, {} needed for {} ranks", directory,
                         format_bytes(room), format_bytes(need), comm.size());
    } else if (why != nullptr) {
      *why = "the shared-memory directory has no room for the arena";
    }
    return nullptr;  // frees the node communicator
  }
  MPI_Info info = MPI_INFO_NULL;
  MPI_Info_create(&info);
  // Each segment on its own pages, first touched by the rank that owns it.
  MPI_Info_set(info, "alloc_shared_noncontig", "true");
  void* base = nullptr;
  auto segment_bytes = [&](int rank) { return arena->bytes_ + (rank == 0 ? kClaimsBytes : 0); };
  const int rc = MPI_Win_allocate_shared(MPI_Aint(segment_bytes(comm.rank())), 1, info, node, &base,
                                         &arena->window_);
  MPI_Info_free(&info);
  check_mpi(rc, "MPI_Win_allocate_shared");
  arena->own_ = static_cast<std::byte*>(base);
  arena->segments_.resize(std::size_t(comm.size()));
  for (int r = 0; r < comm.size(); ++r) {
    MPI_Aint size = 0;
    int unit = 0;
    void* at = nullptr;
    check_mpi(MPI_Win_shared_query(arena->window_, r, &size, &unit, &at), "MPI_Win_shared_query");
    arena->segments_[std::size_t(r)] = static_cast<std::byte*>(at);
  }
  // Past rank 0's blocks, on the next cache line boundary: no block shares it.
  const std::uintptr_t past = reinterpret_cast<std::uintptr_t>(arena->segments_[0] + arena->bytes_);
  arena->claims_ =
      reinterpret_cast<std::uint64_t*>((past + kCacheLine - 1) / kCacheLine * kCacheLine);
  // Published to the other ranks by the collectives below.
  if (comm.rank() == 0) arena->claims().store(0, std::memory_order_relaxed);
  // A first touch of a shared page faults in every process that touches it
  // (a few us each here, more than compositing the page): every rank maps
  // every segment's pages now, its own first. Where the kernel cannot
  // (before Linux 5.14), pages fault in on first use instead.
  const std::uintptr_t page = std::uintptr_t(sysconf(_SC_PAGESIZE));
  auto populate = [&](int r) {
    const std::uintptr_t at = reinterpret_cast<std::uintptr_t>(arena->segments_[std::size_t(r)]);
    const std::uintptr_t first = at / page * page;
    const std::uintptr_t last = (at + segment_bytes(r) + page - 1) / page * page;
    // EFAULT: a page could not be had (the tmpfs filled up since the check);
    // EINVAL: a kernel before 5.14, whose pages fault in on first use.
    if (segment_bytes(r) > 0 &&
        madvise(reinterpret_cast<void*>(first), last - first, MADV_POPULATE_WRITE) != 0 &&
        errno != EINVAL) {
      return false;
    }
    return true;
  };
  int failed = populate(comm.rank()) ? 0 : 1;
  check_mpi(MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_MAX, node), "MPI_Allreduce");
  for (int r = 0; r < comm.size() && failed == 0; ++r) {
    if (r != comm.rank() && !populate(r)) failed = 1;
  }
  check_mpi(MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_MAX, node), "MPI_Allreduce");
  if (failed != 0) {
    if (why != nullptr) *why = "the shared-memory directory ran out of room mapping the arena";
    return nullptr;  // frees the window and the node communicator
  }
  // One passive epoch for the window's life: MPI_Win_sync needs one.
  check_mpi(MPI_Win_lock_all(MPI_MODE_NOCHECK, arena->window_), "MPI_Win_lock_all");
  arena->locked_ = true;
  if (arena->bytes_ > 0) arena->free_.emplace(0, arena->bytes_);
  return arena;
}

SharedArena::~SharedArena() {
  if (window_ != MPI_WIN_NULL) {
    if (locked_) MPI_Win_unlock_all(window_);
    MPI_Win_free(&window_);
  }
  if (node_ != MPI_COMM_NULL) MPI_Comm_free(&node_);
}

std::optional<Image> SharedArena::try_take(ImageType type, int width, int height) {
  const std::size_t need = std::max(round_up(image_bytes(type, width, height)), kBlockAlignment);
  std::lock_guard lock(mutex_);
  for (auto it = free_.begin(); it != free_.end(); ++it) {
    if (it->second < need) continue;
    const std::size_t offset = it->first;
    const std::size_t left = it->second - need;
    free_.erase(it);
    if (left > 0) free_.emplace(offset + need, left);
    used_.emplace(offset, need);
    used_bytes_ += need;
    return Image::for_overwrite_in(type, width, height, segment_base() + offset, need, *this);
  }
  return std::nullopt;
}

std::optional<Image> SharedArena::try_copy(const Image& image) {
  std::optional<Image> out = try_take(image.type(), image.width(), image.height());
  if (!out) return out;
  const auto* from = static_cast<const std::byte*>(image.block());
  // Depth and the payload planes are one block, depth first.
  std::copy(from, from + image.bytes(), reinterpret_cast<std::byte*>(out->depth().data()));
  out->background_outside(image.written(), image.drawn());
  return out;
}

std::size_t SharedArena::used_bytes() const {
  std::lock_guard lock(mutex_);
  return used_bytes_;
}

std::optional<std::size_t> SharedArena::offset_of(const Image& image) const {
  const std::byte* at = static_cast<const std::byte*>(image.block());
  const std::byte* base = segment_base();
  if (at == nullptr || at < base || at >= base + bytes_) return std::nullopt;
  const std::size_t offset = std::size_t(at - base);
  std::lock_guard lock(mutex_);
  const auto it = used_.find(offset);
  if (it == used_.end() || it->second < image.bytes()) return std::nullopt;
  return offset;
}

void SharedArena::synchronise() const {
  check_mpi(MPI_Win_sync(window_), "MPI_Win_sync");
  check_mpi(MPI_Barrier(node_), "MPI_Barrier");
  check_mpi(MPI_Win_sync(window_), "MPI_Win_sync");
}

void SharedArena::give_back(void* block) noexcept {
  const std::size_t offset = std::size_t(static_cast<std::byte*>(block) - segment_base());
  std::lock_guard lock(mutex_);
  const auto used = used_.find(offset);
  if (used == used_.end()) return;  // not ours: cannot happen through Image
  std::size_t first = offset, size = used->second;
  used_bytes_ -= size;
  used_.erase(used);
  // Merge with the free neighbours on both sides.
  auto next = free_.lower_bound(first);
  if (next != free_.end() && next->first == first + size) {
    size += next->second;
    next = free_.erase(next);
  }
  if (next != free_.begin()) {
    auto before = std::prev(next);
    if (before->first + before->second == first) {
      first = before->first;
      size += before->second;
      free_.erase(before);
    }
  }
  free_.emplace(first, size);
}

}  // namespace cinesched
