#include "composite/compositor.hpp"

#include <mpi.h>

#include <algorithm>
#include <climits>
#include <stdexcept>
#include <string>

#include "composite/agree.hpp"
#include "composite/buffer_pool.hpp"
#include "composite/registry.hpp"
#include "composite/shared_arena.hpp"
#include "composite/shared_composite.hpp"
#include "composite/swap_composite.hpp"

namespace cinesched {
namespace {

// What a group of a batch composited at once may hold (see multi_composite):
// a share of a last-level cache. On this VM's 32 MiB L3, dense 1024^2 static
// images at 2 ranks composited 1.5 ms per image in groups of 32 MiB and
// 1.0 ms in groups of 16 MiB (one image per rank).
constexpr std::size_t kGroupBytes = std::size_t(16) << 20;

}  // namespace

CompositorKind parse_compositor(std::string_view text) {
  for (const CompositorEntry& entry : compositors()) {
    if (entry.name == text) return entry.kind;
  }
  std::string allowed;
  for (const CompositorEntry& entry : compositors()) {
    allowed += (allowed.empty() ? "" : ", ") + std::string(entry.name);
  }
  throw std::invalid_argument("unknown compositor '" + std::string(text) +
                              "' (allowed: " + allowed + ")");
}

std::string_view to_string(CompositorKind kind) { return compositor(kind).name; }

CompositeTransport parse_composite_transport(std::string_view text) {
  for (const CompositeTransport t :
       {CompositeTransport::automatic, CompositeTransport::messages, CompositeTransport::shared}) {
    if (to_string(t) == text) return t;
  }
  throw std::invalid_argument("unknown composite transport '" + std::string(text) +
                              "' (allowed: auto, messages, shared)");
}

std::string_view to_string(CompositeTransport transport) {
  switch (transport) {
    case CompositeTransport::messages:
      return "messages";
    case CompositeTransport::shared:
      return "shared";
    default:
      return "auto";
  }
}

CompositeContext::CompositeContext(const Comm& comm, std::size_t cache_bytes,
                                   std::size_t chunk_words)
    : comm_(comm.duplicate()),
      pool_(std::make_unique<BufferPool>(cache_bytes)),
      chunk_words_(std::clamp(chunk_words, std::size_t(16), std::size_t(INT_MAX))) {}

CompositeContext::~CompositeContext() = default;

bool CompositeContext::share_node_memory(std::size_t bytes, std::string* why) {
  arena_.reset();
  arena_ = SharedArena::create(comm_, bytes, why);
  return arena_ != nullptr;
}

std::vector<int> default_owners(int n, int ranks) {
  std::vector<int> owners(std::size_t(n < 0 ? 0 : n));
  for (int i = 0; i < n; ++i) owners[i] = i % ranks;
  return owners;
}

std::optional<Image> composite_image(CompositeContext& context, const Image& local, int root,
                                     const CompositeOptions& options, CompositeStats& stats) {
  const Image* locals[1] = {&local};
  const int owners[1] = {root};
  std::vector<Image> owned = multi_composite(context, locals, owners, options, stats);
  if (owned.empty()) return std::nullopt;
  return std::move(owned.front());
}

std::vector<Image> multi_composite(CompositeContext& context, std::span<const Image* const> locals,
                                   std::span<const int> owners, const CompositeOptions& options,
                                   CompositeStats& stats) {
  const Comm& own = context.comm();
  const int ranks = own.size();
  // Every check is local, then agreed on by all ranks, so bad arguments throw
  // everywhere instead of leaving the ranks that accepted them waiting.
  std::string error;
  std::optional<SwapSchedule> schedule;
  Signature signature;
  signature.add(locals.size());
  signature.add(int(options.algorithm));
  signature.add(int(options.transport));
  for (int k : options.radix_k) signature.add(k);
  if (owners.size() != locals.size()) {
    error = "multi_composite: " + std::to_string(owners.size()) + " owners for " +
            std::to_string(locals.size()) + " images";
  }
  for (std::size_t i = 0; error.empty() && i < locals.size(); ++i) {
    if (locals[i] == nullptr) {
      error = "multi_composite: image " + std::to_string(i) + " is null";
    } else if (owners[i] < 0 || owners[i] >= ranks) {
      error = "multi_composite: owner " + std::to_string(owners[i]) + " of image " +
              std::to_string(i) + " is not a rank of the " + std::to_string(ranks);
    } else if (locals[i]->type() != locals.front()->type()) {
      error = "multi_composite: image " + std::to_string(i) + " differs in type from image 0";
    } else {
      signature.add(int(locals[i]->type()));
      signature.add(locals[i]->width());
      signature.add(locals[i]->height());
      signature.add(owners[i]);
    }
  }
  if (error.empty()) {
    try {
      schedule.emplace(compositor(options.algorithm).schedule(ranks, options));
    } catch (const std::invalid_argument& e) {
      error = e.what();
    }
  }
  agree(own, error, signature, "multi_composite");
  if (std::optional<std::vector<Image>> done =
          shared_composite(context, locals, owners, options, stats)) {
    ++stats.in_place_calls;
    return std::move(*done);
  }
  ++stats.message_calls;
  // A batch goes as groups of consecutive images (P of them, one per owner,
  // under default_owners) of about kGroupBytes, each group one
  // swap_composite: every message of a group is posted at once, and a whole
  // batch in flight streams every buffer, sub-image and output through
  // memory, where a group's stay in the cache between encoding, sending and
  // compositing them (docs/PERFORMANCE.md, "Compositing what was drawn").
  // Images composite independently, so the result is the same.
  const std::size_t n = locals.size();
  std::size_t bytes = 0;
  for (const Image* image : locals) bytes = std::max(bytes, image->bytes());
  // A group holds per_owner images of each owner the batch has, not of
  // every rank: with every image on one rank (MC then gather in one step),
  // P images per group would have each rank composite whole images, most of
  // them to send on, twice the working set of C(i)'s halves (12-19 % slower
  // per image than C(i) on dense explorable 1024^2 images at 2 ranks; one
  // image per group equals C(i) keeping its outputs: docs/PERFORMANCE.md,
  // "Compositing what was drawn").
  std::vector<bool> is_owner(std::size_t(ranks), false);
  for (const int o : owners) is_owner[std::size_t(o)] = true;
  const std::size_t distinct = std::size_t(std::count(is_owner.begin(), is_owner.end(), true));
  const std::size_t per_owner =
      std::max<std::size_t>(1, kGroupBytes / std::max<std::size_t>(1, bytes * std::size_t(ranks)));
  // Small images still go up to P at a time (as many as fill half a
  // group), so that where one image's exchange is latency rather than bytes
  // (many ranks, few pixels each) a batch to one rank keeps its amortisation.
  const std::size_t latency_floor =
      std::min<std::size_t>(std::size_t(ranks), kGroupBytes / std::max<std::size_t>(1, 2 * bytes));
  const std::size_t group =
      std::max({per_owner * std::max<std::size_t>(1, distinct), latency_floor, std::size_t(1)});
  if (n <= group) return swap_composite(context, *schedule, locals, owners, stats);
  std::vector<Image> owned;
  for (std::size_t first = 0; first < n; first += group) {
    const std::size_t count = std::min(group, n - first);
    std::vector<Image> part = swap_composite(context, *schedule, locals.subspan(first, count),
                                             owners.subspan(first, count), stats);
    for (Image& image : part) owned.push_back(std::move(image));
  }
  return owned;
}

}  // namespace cinesched
