#pragma once
/// @brief The checks of a PLY file that Assimp does not make before it reads one.
///
/// Assimp 5.2 reads a binary PLY body as far as its header says, past the end
/// of a truncated file (SIGSEGV), follows face indices beyond the vertices
/// (SIGSEGV), and quietly drops the elements an ASCII file lacks. So a PLY
/// file is checked against its own header before Assimp sees it: every
/// declared element present, every face index naming a declared vertex and
/// every vertex coordinate finite. Triangle strips (tristrips elements) are
/// refused: Assimp 5.2 keeps one triangle of each, and crashes on some. One
/// pass over the bytes, nothing kept.
#include <string>
#include <string_view>
#include <vector>

namespace cinesched {

/// True if Assimp would read `bytes` as a PLY file: they start with "ply"
/// in any case (its loader's only test), whatever the file is called.
bool looks_like_ply(std::string_view bytes);

/// The bytes to give Assimp for the PLY file `bytes` (and to check): `bytes`
/// themselves, or where Assimp 5.2 would read them one byte off, a copy in
/// `storage`. Its reader takes a '\n' right after the end of a line for part
/// of that end, so a binary body whose first byte is 0x0a (1 in 256 little-
/// endian files: the low byte of the first value), after an end_header line
/// ending in a bare '\n', loses that byte. The copy ends the line with "\r\n",
/// which Assimp reads right.
std::string_view ply_for_assimp(std::string_view bytes, std::string& storage);

/// Why the PLY file `bytes` does not hold what its header declares, or
/// declares no faces, or "": the first problem found, with its element and
/// index ("face 3 of 5").
std::string ply_problem(std::string_view bytes);

/// A PLY file's vertices in file order: their coordinates and one scalar
/// property of each.
struct PlyVertexProperty {
  std::vector<float> xyz;     // 3 per vertex
  std::vector<float> values;  // 1 per vertex
};

/// The vertices of the PLY file `bytes` with the values of their scalar
/// property `name` (a coordinate too), read as ply_problem checks them.
/// Throws std::runtime_error if the file has a problem or its vertices have no
/// scalar property `name` (the message lists those they have).
PlyVertexProperty ply_vertex_property(std::string_view bytes, const std::string& name);

}  // namespace cinesched
