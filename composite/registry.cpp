#include "composite/registry.hpp"

#include <array>
#include <stdexcept>
#include <string>

namespace cinesched {
namespace {

constexpr std::array<CompositorEntry, 3> kCompositors{{
    {CompositorKind::direct_send, "direct-send", &direct_send_schedule},
    {CompositorKind::binary_swap, "binary-swap", &binary_swap_schedule},
    {CompositorKind::radix_k, "radix-k", &radix_k_schedule},
}};

}  // namespace

std::span<const CompositorEntry> compositors() { return kCompositors; }

const CompositorEntry& compositor(CompositorKind kind) {
  const auto index = static_cast<std::size_t>(kind);
  if (index >= kCompositors.size()) {
    throw std::invalid_argument("unknown CompositorKind " + std::to_string(index));
  }
  return kCompositors[index];
}

}  // namespace cinesched
