#pragma once
// Primitive ObjectModels for tests, benchmarks and `funco synth --object box` without the data folder: the
// toolkit's demo sizes (eval::make_demo_shape): a 6 cm cube, an r 3 cm sphere, an r 3 cm x 10 cm cylinder.
#include <string>

#include "models/object/object_model.hpp"

namespace funco::synth {

// "box" | "sphere" | "cylinder"; InputError otherwise. resolution: SDF cells along the longest axis.
object::ObjectModel demo_object(const std::string& kind, int resolution = 48);
bool is_demo_object(const std::string& name);

}  // namespace funco::synth
