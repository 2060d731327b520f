#pragma once
// Config structs expose their fields through a visitor so that apps/ can read
// YAML (unknown keys are an error) and print the effective config without any
// YAML type in a library header:
//
//   struct FooConfig {
//     double voxel_size_m = 0.01;  // voxel edge, metres
//     template <class V> void VisitFields(V& v) { v("voxel_size_m", voxel_size_m); }
//     void Check() const;          // throws s2d::Error naming the field and value
//   };
//
// Supported field types: bool, int, uint64_t, double, std::string, std::vector<int>,
// std::vector<double>, std::vector<std::string>, and nested structs that have VisitFields.
#include <sstream>
#include <string>

#include "s2d/core/error.h"

namespace s2d {

// Throws "<config>.<field> = <value>: <why>" unless `ok`.
template <class T>
void CheckField(bool ok, const char* config, const char* field, const T& value,
                const char* why) {
  if (ok) return;
  std::ostringstream s;
  s << config << "." << field << " = " << value << ": " << why;
  throw Error(s.str());
}

}  // namespace s2d
