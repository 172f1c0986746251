#pragma once
// Functional annotation of a hand from YAML (datasets/annotations/<hand>.yaml, schema in docs/annotation.md).
#include <filesystem>
#include <string>

#include "models/hand/part_schema.hpp"

namespace funco {

Annotation parse_annotation(const std::string& yaml_text, const std::string& where);
Annotation load_annotation(const std::filesystem::path& file);

}  // namespace funco
