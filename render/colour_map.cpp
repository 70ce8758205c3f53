#include "render/colour_map.hpp"

#include <stdexcept>

namespace cinesched {
namespace {

#include "render/colour_maps/tables.inc"

struct Named {
  ColourMap map;
  std::string_view name;
  const std::array<float, 3>* table;
};
constexpr Named kMaps[] = {{ColourMap::viridis, "viridis", kViridis},
                           {ColourMap::inferno, "inferno", kInferno},
                           {ColourMap::cividis, "cividis", kCividis},
                           {ColourMap::cool_warm, "cool-warm", kCoolWarm},
                           {ColourMap::greyscale, "greyscale", kGreyscale}};

}  // namespace

ColourMap parse_colour_map(std::string_view text) {
  for (const Named& m : kMaps)
    if (m.name == text) return m.map;
  throw std::invalid_argument("unknown colour map '" + std::string(text) +
                              "'; allowed: " + colour_map_names());
}

std::string_view to_string(ColourMap map) {
  for (const Named& m : kMaps)
    if (m.map == map) return m.name;
  return "unknown";
}

std::string colour_map_names() {
  std::string names;
  for (const Named& m : kMaps) names += (names.empty() ? "" : ", ") + std::string(m.name);
  return names;
}

const std::array<float, 3>* colour_table(ColourMap map) {
  for (const Named& m : kMaps)
    if (m.map == map) return m.table;
  return kViridis;
}

}  // namespace cinesched
