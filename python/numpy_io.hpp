#pragma once
/// @brief numpy arrays across the Python boundary: the host's arrays read in
/// place after checking them, images and meshes handed out as new arrays.
///
/// Everything here touches Python objects: call it holding the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <span>
#include <string_view>

#include <cinesched/render/geometry.hpp>
#include <cinesched/tasks/image_sink.hpp>

namespace cinesched::python {

namespace py = pybind11;

/// `obj`'s elements in place, as rows of `columns` values (0: a 1-d array).
/// Throws std::invalid_argument naming `name` unless `obj` is a C-contiguous
/// numpy array of T (float or std::uint32_t) of that shape: converting would
/// copy, and the Session takes the host's arrays without a copy. The span
/// lives as long as `obj` does and is not resized.
template <class T>
std::span<const T> rows_of(py::handle obj, std::string_view name, int columns);

/// One image delivered to a Python callback, copied (the Image lives only
/// during the call): time, cycle, step, view, phi, theta, type and depth
/// (H, W) float32 (inf = background), then for static images rgba (H, W, 4)
/// uint8, for explorable ones scalar (H, W) float32 and normal (H, W, 3)
/// float32 (unit normals, 0 on background). Row 0 is the image's top row.
py::dict image_event(const ImageEvent& event);

/// `mesh` as (positions (N, 3) float32, indices (M, 3) uint32, scalars (N,)
/// float32), arrays that own its vectors: no copy.
py::tuple mesh_arrays(TriangleMesh mesh);

}  // namespace cinesched::python
