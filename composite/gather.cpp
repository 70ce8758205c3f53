// Gather of composited images to one root: each owner sends a small header
// (type, width, height) for every image it owns, then their active-pixel
// encodings in chunk messages; root allocates from the headers, so only
// owners need to know image sizes. At most kWindow chunks are in flight on
// each side, so a gather reuses a few pool buffers whatever the batch size.
#include <algorithm>
#include <array>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include "composite/active_pixels.hpp"
#include "composite/agree.hpp"
#include "composite/compositor.hpp"
#include "composite/exchange.hpp"
#include "composite/shared_composite.hpp"

namespace cinesched {
namespace {

constexpr int kHeaderTag = 2000;
constexpr int kImageTag = 2001;
constexpr std::size_t kWindow = 16;

std::vector<Image> gather_root(Exchange& ex, std::span<const Image* const> owned,
                               std::span<const int> owners) {
  const int me = ex.comm().rank();
  const int n = int(owners.size());
  std::vector<Image> result(n);
  std::vector<std::array<std::uint32_t, 3>> headers(n);
  std::vector<MPI_Request> requests;
  std::vector<int> remote;
  std::size_t next_owned = 0;
  for (int i = 0; i < n; ++i) {
    if (owners[i] == me) {
      // The caller keeps its images; root's own are the only copies made.
      result[i] = *owned[next_owned++];
      continue;
    }
    MPI_Request request;
    check_mpi(MPI_Irecv(headers[i].data(), 3, MPI_UINT32_T, owners[i], kHeaderTag,
                        ex.comm().handle(), &request),
              "MPI_Irecv");
    requests.push_back(request);
    remote.push_back(i);
  }
  if (requests.empty()) return result;
  check_mpi(MPI_Waitall(int(requests.size()), requests.data(), MPI_STATUSES_IGNORE), "MPI_Waitall");
  // Every chunk to receive, in batch order: receives are posted in this
  // order, which is each owner's sending order, as MPI matching needs.
  struct Chunk {
    int image;
    std::size_t first;
    std::size_t last;
  };
  std::vector<Chunk> chunks;
  for (const int i : remote) {
    const auto& h = headers[i];
    if (h[0] > 1) throw std::runtime_error("gather: bad image type in header");
    result[i] = ex.new_image(static_cast<ImageType>(h[0]), int(h[1]), int(h[2]));
    for_each_chunk(ex.chunk_words(), 0, result[i].pixels(), result[i].planes(),
                   [&](std::size_t a, std::size_t b) {
                     chunks.push_back({i, a, b});
                   });
  }
  const std::size_t slots = std::min(kWindow, chunks.size());
  std::vector<PooledBuffer> inbox(slots);
  std::vector<std::size_t> chunk_in(slots);  // which chunk each slot receives
  requests.assign(slots, MPI_REQUEST_NULL);
  std::size_t next = 0;
  auto post = [&](std::size_t slot) {
    const Chunk& c = chunks[next];
    chunk_in[slot] = next++;
    requests[slot] =
        ex.receive(inbox[slot], max_encoded_words(c.last - c.first, result[c.image].planes()),
                   owners[c.image], kImageTag);
  };
  for (std::size_t slot = 0; slot < slots; ++slot) post(slot);
  for (std::size_t done = 0; done < chunks.size(); ++done) {
    int slot = MPI_UNDEFINED;
    MPI_Status status;
    check_mpi(MPI_Waitany(int(slots), requests.data(), &slot, &status), "MPI_Waitany");
    const Chunk& c = chunks[chunk_in[slot]];
    Image& image = result[c.image];
    const PixelSegmentRef dst{pixels_of(image, c.first), c.last - c.first};
    if (!ex.arrived_into(inbox[slot], status, dst, image.planes())) {
      decode_active_pixels(inbox[slot].words(), {&dst, 1}, image.planes());
    }
    inbox[slot] = PooledBuffer();  // back to the pool, for the next chunk
    if (next < chunks.size()) post(std::size_t(slot));
  }
  return result;
}

void gather_send(Exchange& ex, std::span<const Image* const> owned, int root) {
  std::vector<std::array<std::uint32_t, 3>> headers(owned.size());
  std::vector<MPI_Request> requests(owned.size(), MPI_REQUEST_NULL);
  // Every header first: root waits for all of them before it posts a chunk
  // receive, while the chunk sends below wait for root's receives.
  for (std::size_t j = 0; j < owned.size(); ++j) {
    const Image& image = *owned[j];
    headers[j] = {std::uint32_t(image.type()), std::uint32_t(image.width()),
                  std::uint32_t(image.height())};
    check_mpi(MPI_Isend(headers[j].data(), 3, MPI_UINT32_T, root, kHeaderTag, ex.comm().handle(),
                        &requests[j]),
              "MPI_Isend");
  }
  for (const Image* owned_image : owned) {
    const Image& image = *owned_image;
    ex.send_chunks(
        0, image.pixels(), image.planes(),
        [&image](std::size_t a, std::size_t b) {
          return std::vector<PixelSegment>{{pixels_of(image, a), b - a}};
        },
        root, kImageTag);
  }
  check_mpi(MPI_Waitall(int(requests.size()), requests.data(), MPI_STATUSES_IGNORE), "MPI_Waitall");
  ex.wait_sends();
}

}  // namespace

std::vector<Image> gather_images(CompositeContext& context, std::span<const Image* const> owned,
                                 std::span<const int> owners, int root, CompositeStats& stats) {
  const Comm& own = context.comm();
  std::string error;
  Signature signature;
  signature.add(owners.size());
  signature.add(root);
  std::size_t mine = 0;
  for (std::size_t i = 0; i < owners.size(); ++i) {
    signature.add(owners[i]);
    if (owners[i] < 0 || owners[i] >= own.size()) {
      error = "gather_images: owner " + std::to_string(owners[i]) + " of image " +
              std::to_string(i) + " is not a rank";
    }
    if (owners[i] == own.rank()) ++mine;
  }
  if (root < 0 || root >= own.size()) {
    error = "gather_images: root " + std::to_string(root) + " is not a rank";
  } else if (error.empty() && mine != owned.size()) {
    error = "gather_images: rank " + std::to_string(own.rank()) + " owns " + std::to_string(mine) +
            " images but passed " + std::to_string(owned.size());
  }
  for (std::size_t j = 0; error.empty() && j < owned.size(); ++j) {
    if (owned[j] == nullptr) error = "gather_images: image " + std::to_string(j) + " is null";
  }
  agree(own, error, signature, "gather_images");
  if (auto done = shared_gather(context, owned, owners, root)) {
    ++stats.in_place_calls;
    return std::move(*done);
  }
  ++stats.message_calls;
  try {
    Exchange ex(context, stats, kWindow);
    if (own.rank() == root) return gather_root(ex, owned, owners);
    gather_send(ex, owned, root);
    return {};
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cinesched gather: rank %d failed: %s; aborting\n", own.rank(), e.what());
    own.abort(3);
  }
}

}  // namespace cinesched
