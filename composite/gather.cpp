// Gather of composited images to one root: each owner sends a small header
// (type, width, height) and the active-pixel encoding of every image it owns;
// root allocates from the headers, so only owners need to know image sizes.
#include <array>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>

#include "composite/active_pixels.hpp"
#include "composite/agree.hpp"
#include "composite/compositor.hpp"
#include "composite/exchange.hpp"

namespace cinesched {
namespace {

constexpr int kHeaderTag = 2000;
constexpr int kImageTag = 2001;

PixelSegment whole(const Image& image) {
  return {
      {image.depth().data(), image.planes() > 0 ? image.plane(0).data() : nullptr, image.pixels()},
      image.pixels()};
}

std::vector<Image> gather_root(Exchange& ex, std::vector<Image>& owned,
                               std::span<const int> owners) {
  const int me = ex.comm().rank();
  const int n = int(owners.size());
  std::vector<Image> result(n);
  std::vector<std::array<std::uint32_t, 3>> headers(n);
  std::vector<MPI_Request> requests;
  std::vector<int> remote;
  std::size_t next = 0;
  for (int i = 0; i < n; ++i) {
    if (owners[i] == me) {
      result[i] = std::move(owned[next++]);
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
  std::vector<PooledBuffer> inbox(remote.size());
  for (std::size_t r = 0; r < remote.size(); ++r) {
    const int i = remote[r];
    const auto& h = headers[i];
    if (h[0] > 1) throw std::runtime_error("gather: bad image type in header");
    result[i] = Image(static_cast<ImageType>(h[0]), int(h[1]), int(h[2]));
    requests[r] = ex.receive(inbox[r], max_encoded_words(result[i].pixels(), result[i].planes()),
                             owners[i], kImageTag);
  }
  for (std::size_t done = 0; done < remote.size(); ++done) {
    int r = MPI_UNDEFINED;
    MPI_Status status;
    check_mpi(MPI_Waitany(int(requests.size()), requests.data(), &r, &status), "MPI_Waitany");
    Image& image = result[remote[r]];
    ex.arrived(inbox[r], status);
    const PixelSegment w = whole(image);
    const PixelSegmentRef dst{
        {image.depth().data(), image.planes() > 0 ? image.plane(0).data() : nullptr,
         image.pixels()},
        w.count};
    composite_active_pixels(inbox[r].words(), {&dst, 1}, image.planes(), true);
    inbox[r] = PooledBuffer();
  }
  return result;
}

void gather_send(Exchange& ex, const std::vector<Image>& owned, int root) {
  std::vector<std::array<std::uint32_t, 3>> headers(owned.size());
  std::vector<MPI_Request> requests(owned.size(), MPI_REQUEST_NULL);
  for (std::size_t j = 0; j < owned.size(); ++j) {
    const Image& image = owned[j];
    headers[j] = {std::uint32_t(image.type()), std::uint32_t(image.width()),
                  std::uint32_t(image.height())};
    check_mpi(MPI_Isend(headers[j].data(), 3, MPI_UINT32_T, root, kHeaderTag, ex.comm().handle(),
                        &requests[j]),
              "MPI_Isend");
    const PixelSegment w = whole(image);
    ex.send(encode_pooled({&w, 1}, image.planes()), root, kImageTag);
  }
  check_mpi(MPI_Waitall(int(requests.size()), requests.data(), MPI_STATUSES_IGNORE), "MPI_Waitall");
  ex.wait_sends();
}

}  // namespace

std::vector<Image> gather_images(const Comm& comm, std::vector<Image> owned,
                                 std::span<const int> owners, int root, CompositeStats& stats) {
  const Comm own = comm.duplicate();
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
  for (const Image& image : owned) {
    if (error.empty() && max_encoded_words(image.pixels(), image.planes()) > std::size_t(INT_MAX)) {
      error = "gather_images: image too large for one message";
    }
  }
  agree(own, error, signature, "gather_images");
  try {
    Exchange ex(own, stats);
    if (own.rank() == root) return gather_root(ex, owned, owners);
    gather_send(ex, owned, root);
    return {};
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cinesched gather: rank %d failed: %s; aborting\n", own.rank(), e.what());
    own.abort(3);
  }
}

}  // namespace cinesched
