#pragma once
/// @brief The synth-trace JSON file: its schema, atomic writing, and what it may replace.
///
/// Schema (format 1; `cinesched replay` reads it, so keys and their order are fixed):
///   {"source": "synth-trace", "format": 1, "program": "cinesched",
///    "workload", "camera", "images", "image_type", "width", "height", "resolution", "cells",
///    "measured_width", "measured_height", "scale", "ray_sample", "background_fill_seconds",
///    "cost_unit": "single-thread seconds at the full resolution",
///    "rank_counts": [{"ranks", "per_rank": [{"rank", "triangles", "render_costs": [images],
///                                            "active_pixels": [images],
///                                            "written_pixels": [images],
///                                            "written_first": [images]}, ... ranks entries],
///                     "render_sum_of_max_seconds", "render_max_of_sum_seconds",
///                     "ranks_with_geometry", "max_over_mean_triangles"}, ...],
///    "scaling_check": [{"rank", "image", "measured_full_seconds", "scaled_seconds", "ratio"}]}
/// Each per_rank entry is one line, so that the file stays readable at 4096 ranks.
#include <filesystem>
#include <string>

#include "study/synth_trace.hpp"

namespace cinesched {

inline constexpr const char* kSynthTraceSource = "synth-trace";
inline constexpr int kSynthTraceFormat = 1;
inline constexpr const char* kSynthTraceCostUnit = "single-thread seconds at the full resolution";

/// The file's text.
std::string synth_trace_json(const SynthTrace& trace);

/// Why `out` may not be written, or "": it must be absent, or a regular file
/// that is a synth-trace this program wrote ("source": "synth-trace",
/// "program": "cinesched"), in an existing writable directory.
std::string synth_trace_out_problem(const std::filesystem::path& out);

/// Writes `text` to `out` atomically: a temporary file beside it, synced,
/// then renamed over it; `out` is checked again just before. Throws
/// std::runtime_error, leaving `out` as it was.
void write_synth_trace(const std::filesystem::path& out, const std::string& text);

}  // namespace cinesched
