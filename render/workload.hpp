#pragma once
/// @brief Workloads: each rank builds only the triangles of its own block.
#include <cstdint>
#include <string>
#include <string_view>

#include "render/decomposition.hpp"
#include "render/geometry.hpp"

namespace cinesched {

enum class WorkloadKind { balanced, imbalanced, slice, isosurface, mesh };

struct WorkloadSpec {
  WorkloadKind kind = WorkloadKind::imbalanced;
  std::string mesh_path;  // for WorkloadKind::mesh only
  /// A mesh file's vertex property that is its scalar (read_mesh); empty: its height.
  std::string colour_by;
};

/// Parses "balanced", "imbalanced", "slice", "isosurface" or "mesh:PATH";
/// throws std::invalid_argument naming the allowed values otherwise.
WorkloadSpec parse_workload(std::string_view text);
std::string to_string(const WorkloadSpec& spec);

/// The box to decompose for `spec`: `default_domain`, or for a mesh workload
/// the file's mesh_domain (the file read and checked, see read_mesh).
Box workload_domain(const WorkloadSpec& spec, const Box& default_domain);

/// The triangles `rank` owns under `spec`; a mesh workload reads its file
/// (use workload_geometry to read it once for the domain and the triangles).
TriangleMesh build_workload(const WorkloadSpec& spec, const Decomposition& decomposition, int rank);

/// About the most bytes `rank` holds while its share of `spec` is built and
/// put in a Renderer (the triangles, Embree's copy and BVH; for the
/// isosurface the field sampled on the block's vertices): what --cells
/// costs. A closed form of the block's extent, calibrated on this project's
/// machine (render_test checks it against real builds); 0 for a mesh file,
/// whose size does not follow the cells.
std::uint64_t workload_bytes(const WorkloadSpec& spec, const Decomposition& decomposition,
                             int rank);

/// What one rank renders: the decomposition of the whole domain, and the
/// triangles of the rank's block.
struct RankGeometry {
  Decomposition decomposition;
  int rank = 0;
  TriangleMesh triangles;
};

/// `rank`'s geometry under `spec` for `ranks` ranks and `cells` cells per
/// axis, over `default_domain` or, for a mesh workload, the file's own
/// domain (mesh_domain), the file read once. Throws MeshFileError for a mesh
/// file that cannot be rendered, std::invalid_argument for a grid that
/// cannot be decomposed.
RankGeometry workload_geometry(const WorkloadSpec& spec, const Box& default_domain, int ranks,
                               int cells, int rank);

}  // namespace cinesched
