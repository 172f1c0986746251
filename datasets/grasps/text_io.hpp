#pragma once
// Grasp record files in text form (docs/formats.md has the full specification):
//   CSV   header + one record per line; pose layout  hand,object,tx,ty,tz,qw,qx,qy,qz,q[,method,seed,score]
//         or D(R,O) layout hand,object,dro_q[,method,seed,score]; `q`/`dro_q` hold space-separated numbers.
//   JSONL one JSON object per line: {"hand","object","t":[3],"quat_wxyz":[4],"q":[D]} or {"hand","object","dro_q":[6+D]},
//         optional "method", "seed", "score".
// Readers check everything and throw InputError "file:line:column: ..." (column = 1-based CSV column or JSON key).
// Writers validate first and write atomically.
#include <cstddef>
#include <filesystem>
#include <vector>

#include "datasets/grasps/record.hpp"

namespace funco::grasps {

// The longest line a CSV or JSONL reader accepts (a record of 1024 joints is ~30 kB): a longer one is refused,
// naming file:line, before it is parsed.
inline constexpr size_t kMaxLineBytes = size_t(1) << 20;

enum class Layout { Pose, Dro };

void write_csv(const std::filesystem::path& path, const std::vector<GraspRecord>& records, Layout layout = Layout::Pose);
std::vector<GraspRecord> read_csv(const std::filesystem::path& path);  // layout taken from the header

void write_jsonl(const std::filesystem::path& path, const std::vector<GraspRecord>& records, Layout layout = Layout::Pose);
std::vector<GraspRecord> read_jsonl(const std::filesystem::path& path);

// Text parsers behind the readers (`where` is the file name used in messages).
std::vector<GraspRecord> parse_csv(std::string_view text, const std::string& where);
std::vector<GraspRecord> parse_jsonl(std::string_view text, const std::string& where);

// Dispatch on the extension: .csv, .jsonl, .fgs (binary grasp set), .pt (D(R,O) cmap_dataset.pt).
std::vector<GraspRecord> read_grasps(const std::filesystem::path& path);
// The same on bytes already read from `path` (which gives the type and names the file in errors).
std::vector<GraspRecord> parse_grasps(std::string_view bytes, const std::filesystem::path& path);
void write_grasps(const std::filesystem::path& path, const std::vector<GraspRecord>& records);

}  // namespace funco::grasps
