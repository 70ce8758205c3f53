#pragma once
/// @brief The paper's figures as CSV text (docs/paper/*.csv, built in by CMake).
namespace cinesched {

extern const char* const kPaperFigure1;  // image_type,algorithm,average_speedup
/// workload,image_type,algorithm,cinema,inverse_cinema,surface (100 images)
extern const char* const kPaperFigure2;
/// workload,camera,images_20,images_40,images_60,images_80,images_100
extern const char* const kPaperFigure4;
/// image_type,algorithm,cinema,inverse_cinema,surface (isosurface, 100 images)
extern const char* const kPaperTable1;
/// algorithm,image_type,ranks,speedup_over_alg1,composite_over_render_ratio (40 images)
extern const char* const kPaperTable2;
/// workload,ranks,share_of_ranks_with_geometry (the Lulesh workloads it states)
extern const char* const kPaperWorkloads;

}  // namespace cinesched
