#include "numpy_io.hpp"

#include <bit>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <cinesched/render/normal_encoding.hpp>

namespace cinesched::python {
namespace {

template <class T>
constexpr std::string_view dtype_name() {
  static_assert(std::is_same_v<T, float> || std::is_same_v<T, std::uint32_t>);
  return std::is_same_v<T, float> ? "float32" : "uint32";
}

std::string shape_text(const py::array& a) {
  std::string text = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) text += (d ? ", " : "") + std::to_string(a.shape(d));
  return text + (a.ndim() == 1 ? ",)" : ")");
}

}  // namespace

template <class T>
std::span<const T> rows_of(py::handle obj, std::string_view name, int columns) {
  const std::string dtype(dtype_name<T>());
  const std::string wanted = std::string(name) + " must be a C-contiguous numpy array of " + dtype +
                             " with shape " +
                             (columns ? "(N, " + std::to_string(columns) + ")" : "(N,)");
  if (!py::isinstance<py::array>(obj)) {
    throw std::invalid_argument(wanted + ", not " +
                                std::string(py::str(obj.get_type().attr("__name__"))));
  }
  const auto a = py::reinterpret_borrow<py::array>(obj);
  const bool dtype_ok = py::isinstance<py::array_t<T>>(obj);
  const bool shape_ok = columns == 0 ? a.ndim() == 1 : a.ndim() == 2 && a.shape(1) == columns;
  const bool contiguous = (a.flags() & py::array::c_style) != 0;
  if (!dtype_ok || !shape_ok || !contiguous) {
    throw std::invalid_argument(wanted + "; got " + (contiguous ? "" : "a non-contiguous ") +
                                std::string(py::str(a.dtype())) + " array of shape " +
                                shape_text(a) + " (np.ascontiguousarray(x, dtype=np." + dtype +
                                ") makes one)");
  }
  return {static_cast<const T*>(a.data()), std::size_t(a.size())};
}

template std::span<const float> rows_of<float>(py::handle, std::string_view, int);
template std::span<const std::uint32_t> rows_of<std::uint32_t>(py::handle, std::string_view, int);

py::dict image_event(const ImageEvent& event) {
  const Image& image = event.image;
  const py::ssize_t h = image.height(), w = image.width();
  const std::size_t n = image.pixels();
  py::dict d;
  d["time"] = event.step.time;
  d["cycle"] = event.step.cycle;
  d["step"] = event.step.index;
  d["view"] = event.view;
  d["phi"] = event.camera.phi;
  d["theta"] = event.camera.theta;
  d["type"] = std::string(to_string(image.type()));

  const auto depth_in = image.depth();
  py::array_t<float> depth({h, w});
  std::copy(depth_in.begin(), depth_in.end(), depth.mutable_data());
  d["depth"] = depth;

  if (image.type() == ImageType::static_color) {
    const std::vector<std::uint8_t> bytes = image.rgba();
    py::array_t<std::uint8_t> rgba({h, w, py::ssize_t(4)});
    std::copy(bytes.begin(), bytes.end(), rgba.mutable_data());
    d["rgba"] = rgba;
    return d;
  }
  // Explorable: the planes as the OpenEXR files hold them (tasks/image_files.cpp).
  const auto scalar_in = image.plane(0), nu = image.plane(1), nv = image.plane(2);
  py::array_t<float> scalar({h, w}), normal({h, w, py::ssize_t(3)});
  float* s = scalar.mutable_data();
  float* nrm = normal.mutable_data();
  for (std::size_t i = 0; i < n; ++i) {
    if (depth_in[i] == kBackgroundDepth) {
      s[i] = nrm[3 * i] = nrm[3 * i + 1] = nrm[3 * i + 2] = 0.0f;
      continue;
    }
    s[i] = std::bit_cast<float>(scalar_in[i]);
    const Vec3 v = decode_octahedral({std::bit_cast<float>(nu[i]), std::bit_cast<float>(nv[i])});
    nrm[3 * i] = v.x;
    nrm[3 * i + 1] = v.y;
    nrm[3 * i + 2] = v.z;
  }
  d["scalar"] = scalar;
  d["normal"] = normal;
  return d;
}

py::tuple mesh_arrays(TriangleMesh mesh) {
  auto owned = std::make_unique<TriangleMesh>(std::move(mesh));
  py::capsule owner(owned.get(), [](void* p) { delete static_cast<TriangleMesh*>(p); });
  const TriangleMesh& m = *owned.release();
  const auto vertices = py::ssize_t(m.vertex_count()), triangles = py::ssize_t(m.triangle_count());
  py::array_t<float> positions({vertices, py::ssize_t(3)}, m.positions.data(), owner);
  py::array_t<std::uint32_t> indices({triangles, py::ssize_t(3)}, m.indices.data(), owner);
  py::array_t<float> scalars({py::ssize_t(m.scalars.size())}, m.scalars.data(), owner);
  return py::make_tuple(positions, indices, scalars);
}

}  // namespace cinesched::python
