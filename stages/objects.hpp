#pragma once
// The `objects` stage, as the pipeline sees it: cached per-object models (repair, mass properties, surface
// samples, SDF) with StageCache, incremental and corruption-safe. The implementation lives in
// datasets/object/object_cache.* (library funco_object) so that tests/object, which links funco_object
// only, tests it directly; this header is the stage-facing name for it.
#include "datasets/object/object_cache.hpp"

namespace funco::stages {

using object::kObjectsStageVersion;
using object::load_object;
using object::object_cache_key;
using object::ObjectResult;
using object::ObjectsOptions;
using object::run_objects_stage;

}  // namespace funco::stages
