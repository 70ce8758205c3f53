#pragma once
/// @brief SharedArena: image memory every rank of one node reads and writes in place.
///
/// One MPI-3 shared-memory window (MPI_Win_allocate_shared) over the ranks of
/// a communicator that all share one node: each rank's segment holds images
/// (Image::for_overwrite_in) that its peers composite straight from, and the
/// images a composite returns, which its peers write their shares into, so
/// that a composite on one node copies no pixel through a message
/// (composite/shared_composite.hpp). Blocks are handed out first-fit, 64-byte
/// aligned; the segment is allocated once, and every rank maps every
/// segment's pages when it is made (a first touch of a shared page faults
/// in each process that touches it), so making it costs about a first touch
/// of its bytes and a composite then faults no page. Images taken from it
/// must be let go before it is destroyed.
/// take() is thread-safe; creation and destruction are collective.
#include <mpi.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "render/image.hpp"
#include "runtime/comm.hpp"

namespace cinesched {

class SharedArena final : public ImageBlockLender {
 public:
  /// Collective over `comm`: an arena of `bytes` per rank if every rank of
  /// `comm` is on one node and the directory Open MPI backs shared windows
  /// with (its `osc_sm_backing_directory`, /dev/shm by default, often 64 MiB
  /// in a container) has room for every rank's segment; nullptr on every
  /// rank otherwise, with the reason in `why` if given.
  static std::unique_ptr<SharedArena> create(const Comm& comm, std::size_t bytes,
                                             std::string* why = nullptr);
  ~SharedArena();
  SharedArena(const SharedArena&) = delete;
  SharedArena& operator=(const SharedArena&) = delete;

  /// An image of this shape in this rank's segment, pixels unspecified
  /// (as Image::for_overwrite), or nullopt if no free block is large enough.
  std::optional<Image> try_take(ImageType type, int width, int height);
  /// A copy of `image` in this rank's segment, drawn where it was, or nullopt.
  std::optional<Image> try_copy(const Image& image);
  /// This rank's segment in bytes, and what of it images hold now.
  std::size_t bytes() const { return bytes_; }
  std::size_t used_bytes() const;

  /// Where an image's planes lie if in this rank's segment: their offset in it.
  std::optional<std::size_t> offset_of(const Image& image) const;
  /// Rank r's segment, as this process maps it.
  std::byte* segment(int rank) const { return segments_[std::size_t(rank)]; }

  /// The node's claim counter, one 64-bit word of its own cache line past
  /// rank 0's blocks, which every rank maps: an in-place composite shares its
  /// rows out by fetch_add on it (composite/shared_composite.cpp). It only
  /// ever grows (a composite starts from the value it finds); lock-free, so
  /// address-free across the processes that map it.
  std::atomic_ref<std::uint64_t> claims() const { return std::atomic_ref<std::uint64_t>(*claims_); }
  /// Called on this rank, if set, between an in-place composite's agreement
  /// and its first claim: tests delay a rank there.
  std::function<void()> before_claiming;

  /// Makes this rank's writes to any segment visible to every rank and theirs
  /// to it, ordering everything before against everything after (collective:
  /// MPI_Win_sync, a barrier, MPI_Win_sync, as the separate memory model needs).
  void synchronise() const;
  MPI_Win window() const { return window_; }

  void give_back(void* block) noexcept override;

 private:
  SharedArena() = default;
  std::byte* segment_base() const { return own_; }

  MPI_Comm node_ = MPI_COMM_NULL;
  MPI_Win window_ = MPI_WIN_NULL;
  bool locked_ = false;  // in its one passive epoch
  std::size_t bytes_ = 0;
  std::vector<std::byte*> segments_;  // by rank
  std::byte* own_ = nullptr;
  std::uint64_t* claims_ = nullptr;  // in rank 0's segment
  mutable std::mutex mutex_;
  std::map<std::size_t, std::size_t> free_;  // offset -> bytes, apart
  std::map<std::size_t, std::size_t> used_;  // offset -> bytes
  std::size_t used_bytes_ = 0;
};

}  // namespace cinesched
