#pragma once
/// @brief Small value types of the scene: vectors, boxes, triangle meshes.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace cinesched {

struct Vec3 {
  float x = 0, y = 0, z = 0;
  friend bool operator==(const Vec3&, const Vec3&) = default;
};

struct Box {
  Vec3 lo, hi;
};

/// Triangles someone else owns, read in place: xyz positions (3 per vertex),
/// three vertex indices per triangle, and optionally one scalar per vertex.
struct MeshView {
  std::span<const float> positions;
  std::span<const std::uint32_t> indices;
  std::span<const float> scalars;  // empty, or 1 per vertex
};

/// Triangles of one rank: xyz positions, three vertex indices per triangle and
/// one scalar per vertex (what the explorable image records).
struct TriangleMesh {
  std::vector<float> positions;        // 3 per vertex
  std::vector<std::uint32_t> indices;  // 3 per triangle
  std::vector<float> scalars;          // 1 per vertex
  std::size_t triangle_count() const { return indices.size() / 3; }
  std::size_t vertex_count() const { return positions.size() / 3; }
  MeshView view() const { return {positions, indices, scalars}; }
};

}  // namespace cinesched
