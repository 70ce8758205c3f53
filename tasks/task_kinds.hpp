#pragma once
/// @brief The task kinds of an image plan and what their `args` mean.
///
///   render          R(p,i)  rank p      args {i}       out: sub-image i on p
///   composite       C(i)    collective  args {i, root} in: sub-image i on every rank;
///                                                      out: image i on root
///   multi_composite MC(B)   collective  args {i...}    in: sub-images of B on every rank;
///                                                      out: image i on owner(i)
///   gather          G(B)    collective  args {i...}    in: images of B not on root, one
///                                                      per arg; out: the same on root
///   write           W(i..)  rank p      args {i...}    in: images on p; writes files
namespace cinesched::kinds {

inline constexpr const char* render = "render";
inline constexpr const char* composite = "composite";
inline constexpr const char* multi_composite = "multi_composite";
inline constexpr const char* gather = "gather";
inline constexpr const char* write = "write";

}  // namespace cinesched::kinds
