#pragma once
/// @brief OpenEXR encoding through OpenImageIO, in memory (the codec module only).
///
/// An explorable image's file holds channels Z (depth, float), scalar
/// (float) and N.X N.Y N.Z (the unit normal decoded from the octahedral
/// planes), over a data window that is the smallest rectangle holding every
/// covered pixel; the display window is the whole image. Outside the data
/// window every pixel is background (Z = +inf, the rest 0), which is how
/// read_image (tasks/image_codecs.hpp) fills it in. Measured choices:
/// docs/PERFORMANCE.md, "Encoders".
#include <OpenImageIO/imageio.h>

#include <string>
#include <vector>

#include "render/image.hpp"

namespace cinesched {

struct ExrOptions {
  std::string compression = "rle";  ///< OpenImageIO's "compression" attribute
  bool half_normals = true;         ///< N.X N.Y N.Z as half floats
  bool data_window = true;          ///< false: every pixel of the image
};

/// The smallest rectangle inside image.written() that holds every pixel
/// whose depth is not background; empty if there is none.
PixelRect covered_rect(const Image& image);

/// The OpenEXR file of an explorable image. Throws std::runtime_error.
std::vector<unsigned char> encode_explorable_exr(const Image& image,
                                                 const ExrOptions& options = {});

/// The file OpenImageIO's writer for `name`'s extension makes of `pixels`
/// (`format`, interleaved, the spec's data window), on the calling thread.
std::vector<unsigned char> encode_with_oiio(const std::string& name, const OIIO::ImageSpec& spec,
                                            OIIO::TypeDesc format, const void* pixels);

}  // namespace cinesched
