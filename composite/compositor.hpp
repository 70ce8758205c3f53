#pragma once
/// @brief Sort-last depth compositing across the ranks of a communicator.
///
/// Every rank passes its sub-image(s) of the same view(s); the nearest
/// fragment wins each pixel, and on equal depth the fragment of the lower rank
/// wins, so the result never depends on message order or on which rank owned
/// a triangle.
///
/// Every function taking a CompositeContext is collective over its
/// communicator (every rank calls it, in the same order); the context's
/// private duplicate keeps its messages apart from the caller's. Bad or mismatched arguments on any
/// rank throw std::invalid_argument on every rank, before any pixel is sent. Background pixels
/// (depth +inf) must carry zero payload; they are never transferred.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <cinesched/render/image.hpp>
#include <cinesched/runtime/comm.hpp>

namespace cinesched {

enum class CompositorKind { direct_send, binary_swap, radix_k };

/// Parses "direct-send", "binary-swap" or "radix-k"; throws
/// std::invalid_argument naming the allowed values otherwise.
CompositorKind parse_compositor(std::string_view text);
std::string_view to_string(CompositorKind kind);

/// What a composite cost this rank (for run.json and the trace).
struct CompositeStats {
  std::uint64_t bytes_sent = 0;
  std::uint64_t bytes_received = 0;
  /// Calls that ran in place (through the context's arena) and as messages:
  /// what CompositeTransport::automatic became, the same on every rank.
  std::uint32_t in_place_calls = 0, message_calls = 0;
  /// Rows of in-place composites this rank composited. The ranks share each
  /// one's rows out as they come free, so this differs between ranks and
  /// runs; summed over the ranks it is every row of every such composite once.
  std::uint64_t in_place_rows = 0;
};

/// How pixels go between ranks: as messages, or read and written in place
/// through the context's node-shared arena (CompositeContext::share_node_memory),
/// which needs every rank on one node and every input image in the arena.
/// `automatic` takes the shared path wherever it can, the message path
/// otherwise; `shared` throws std::invalid_argument (on every rank) where it cannot.
enum class CompositeTransport { automatic, messages, shared };

/// Parses "auto", "messages" or "shared"; throws std::invalid_argument
/// naming the allowed values otherwise.
CompositeTransport parse_composite_transport(std::string_view text);
std::string_view to_string(CompositeTransport transport);

struct CompositeOptions {
  CompositorKind algorithm = CompositorKind::direct_send;
  CompositeTransport transport = CompositeTransport::automatic;
  /// radix-k group sizes: empty = factor P with target 8 (IceT's default),
  /// one value = factor P with that target, several = exactly these rounds
  /// (their product must be P).
  std::vector<int> radix_k;
};

class BufferPool;
class SharedArena;

/// What compositing keeps between calls, owned by whoever composites (a
/// Session, a test, a benchmark), never by the process: a private duplicate
/// of the communicator, the pool of message buffers reused across calls, and
/// the size of one message.
class CompositeContext {
 public:
  /// Reusing mapped pages avoids a page fault per 4 KiB per call; a batch
  /// needs about 3x its share of the range. Under a memory budget keep 0.
  static constexpr std::size_t kDefaultCacheBytes = std::size_t(256) << 20;
  /// 4 MiB: no message buffer reaches glibc's largest mmap threshold, so with
  /// it raised every buffer comes from the heap and one serves any phase.
  static constexpr std::size_t kDefaultChunkWords = std::size_t(1) << 20;

  /// Collective over `comm` (duplicates it). `cache_bytes`: what the pool
  /// keeps between composites; `chunk_words`: most words in one message
  /// (clamped to 16..INT_MAX; tests use tiny ones), the same on every rank.
  explicit CompositeContext(const Comm& comm, std::size_t cache_bytes = kDefaultCacheBytes,
                            std::size_t chunk_words = kDefaultChunkWords);
  ~CompositeContext();
  CompositeContext(const CompositeContext&) = delete;
  CompositeContext& operator=(const CompositeContext&) = delete;

  const Comm& comm() const { return comm_; }
  BufferPool& pool() { return *pool_; }

  /// Collective: gives this context a node-shared arena of `bytes` per rank
  /// (composite/shared_arena.hpp; replacing any it had, whose images must be
  /// gone) if every rank of the communicator is on one node. Returns whether
  /// it did, the same on every rank. Sub-images taken from it composite in
  /// place, and composites return images in it while it has room.
  /// Where it did not, `why` (if given) says why (rank 0's says the most).
  bool share_node_memory(std::size_t bytes, std::string* why = nullptr);
  /// The arena, or nullptr; it must outlive the images taken from it.
  SharedArena* shared_arena() const { return arena_.get(); }
  std::size_t chunk_words() const { return chunk_words_; }

  /// Where the images a composite returns come from: an image of that
  /// shape whatever its pixels hold, since a composite writes every pixel of
  /// what it returns. By default new memory nobody wrote
  /// (Image::for_overwrite: clearing it first would be one more pass over
  /// every output pixel); a Session hands out recycled ones
  /// (tasks/image_pool.hpp).
  std::function<Image(ImageType, int, int)> new_image = [](ImageType t, int w, int h) {
    return Image::for_overwrite(t, w, h);
  };
  /// The same for the in-place path, whose outputs must lie in the arena:
  /// nullopt where there is no room. Empty: new blocks of the arena.
  std::function<std::optional<Image>(ImageType, int, int)> new_shared_image;

 private:
  Comm comm_;
  std::unique_ptr<BufferPool> pool_;
  std::size_t chunk_words_;
  std::unique_ptr<SharedArena> arena_;  // last: freed before the communicator
};

/// Composites one image; the whole result ends on `root` (returned there,
/// std::nullopt on other ranks). This is C(i) of the paper: composite + gather.
std::optional<Image> composite_image(CompositeContext& context, const Image& local, int root,
                                     const CompositeOptions& options, CompositeStats& stats);

/// Composites a batch of images in one operation (the paper's MC). locals[i]
/// is this rank's sub-image of batch image i; owners[i] is the rank that ends
/// with image i whole. Returns, in batch order, the images this rank owns.
std::vector<Image> multi_composite(CompositeContext& context, std::span<const Image* const> locals,
                                   std::span<const int> owners, const CompositeOptions& options,
                                   CompositeStats& stats);

/// The default owners of a batch of n images: image i on rank i mod `ranks`.
std::vector<int> default_owners(int n, int ranks);

/// Collects composited images on `root`: `owned` are this rank's images of
/// the batch in batch order (what multi_composite returned), read in place and
/// left to the caller. Returns all images in batch order on root (root's own
/// are copied into it), nothing elsewhere. For MC then gather in one step,
/// call multi_composite with every owner = root instead: it sends each
/// composited part to root directly.
std::vector<Image> gather_images(CompositeContext& context, std::span<const Image* const> owned,
                                 std::span<const int> owners, int root, CompositeStats& stats);

}  // namespace cinesched
