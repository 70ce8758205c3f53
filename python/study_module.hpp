#pragma once
/// @brief cinesched.replay() and cinesched.study() (python/study_module.cpp).
#include <pybind11/pybind11.h>

namespace cinesched::python {

/// Adds replay() and study() to the module.
void add_study_functions(pybind11::module_& m);

}  // namespace cinesched::python
