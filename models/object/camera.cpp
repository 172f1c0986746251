#include "models/object/camera.hpp"

#include <cmath>
#include <sstream>
#include <unordered_map>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/error.hpp"
#include "pipeline/core/io.hpp"

namespace funco::object {

CameraIntrinsics CameraIntrinsics::from_json(const nlohmann::json& j, const std::string& where) {
  CameraIntrinsics K;
  auto num = [&](const char* key, bool required, double def) {
    if (!j.contains(key)) {
      if (required) fail_input(where, std::string("missing key '") + key + "'");
      return def;
    }
    if (!j[key].is_number()) fail_input(where, std::string("'") + key + "' is not a number");
    return j[key].get<double>();
  };
  if (!j.is_object()) fail_input(where, "intrinsics must be a JSON object");
  K.fx = num("fx", true, 0), K.fy = num("fy", true, 0), K.cx = num("cx", true, 0), K.cy = num("cy", true, 0);
  K.width = int(num("width", true, 0)), K.height = int(num("height", true, 0));
  K.depth_scale = num("depth_scale", false, 0.001);
  if (!(K.fx > 0 && K.fy > 0 && K.width > 0 && K.height > 0 && K.depth_scale > 0))
    fail_input(where, "fx, fy, width, height and depth_scale must be positive");
  if (j.contains("camera_to_object")) {
    const auto& m = j["camera_to_object"];
    std::vector<double> v;
    if (m.is_array())
      for (const auto& row : m) {
        if (row.is_array())
          for (const auto& x : row) v.push_back(x.is_number() ? x.get<double>() : NAN);
        else v.push_back(row.is_number() ? row.get<double>() : NAN);
      }
    if (v.size() != 16) fail_input(where, "'camera_to_object' must be a 4x4 matrix (row-major)");
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T(r, c) = v[size_t(4 * r + c)];
    if (!T.allFinite() || (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9 ||
        (T.topLeftCorner<3, 3>() * T.topLeftCorner<3, 3>().transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6)
      fail_input(where, "'camera_to_object' is not a rigid transform");
    K.camera_to_object.matrix() = T;
  }
  return K;
}

CameraIntrinsics CameraIntrinsics::load(const std::filesystem::path& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(path));
  } catch (const nlohmann::json::exception& e) {
    fail_input(path.string(), std::string("malformed JSON: ") + e.what());
  }
  return from_json(j, path.string());
}

nlohmann::json CameraIntrinsics::to_json() const {
  nlohmann::json T = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) T.push_back({camera_to_object(r, 0), camera_to_object(r, 1), camera_to_object(r, 2), camera_to_object(r, 3)});
  return {{"fx", fx}, {"fy", fy}, {"cx", cx}, {"cy", cy}, {"width", width}, {"height", height}, {"depth_scale", depth_scale}, {"camera_to_object", T}};
}

namespace {

struct CellKey {
  int64_t x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
  size_t operator()(const CellKey& k) const { return size_t(k.x * 73856093 ^ k.y * 19349663 ^ k.z * 83492791); }
};
CellKey cell_of(const Eigen::Vector3d& p, double size) {
  return {int64_t(std::floor(p.x() / size)), int64_t(std::floor(p.y() / size)), int64_t(std::floor(p.z() / size))};
}

}  // namespace

PointCloud cloud_from_depth(const std::vector<uint16_t>& depth, const std::vector<uint8_t>& mask, const CameraIntrinsics& K,
                            const CloudOptions& opt) {
  const size_t npix = size_t(K.width) * size_t(K.height);
  if (depth.size() != npix) throw InputError("depth image: " + std::to_string(depth.size()) + " pixels, intrinsics say " + std::to_string(npix));
  if (!mask.empty() && mask.size() != npix) throw InputError("mask image: size differs from the depth image");
  PointCloud out;
  std::vector<Eigen::Vector3d> pts;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const size_t i = size_t(v) * size_t(K.width) + size_t(u);
      if (!mask.empty() && mask[i] == 0) continue;
      const double z = depth[i] * K.depth_scale;
      if (depth[i] == 0 || z < opt.min_depth || z > opt.max_depth) continue;
      Eigen::Vector3d pc((u - K.cx) * z / K.fx, (v - K.cy) * z / K.fy, z);
      pts.push_back(K.camera_to_object * pc);
    }
  out.raw_points = pts.size();
  // Voxel down-sampling: one point per occupied voxel, the mean of its points (order of first visit).
  if (opt.voxel > 0) {
    std::unordered_map<CellKey, size_t, CellHash> slot;
    std::vector<Eigen::Vector3d> sum;
    std::vector<int> count;
    for (const auto& p : pts) {
      auto [it, fresh] = slot.emplace(cell_of(p, opt.voxel), sum.size());
      if (fresh) sum.push_back(Eigen::Vector3d::Zero()), count.push_back(0);
      sum[it->second] += p, count[it->second]++;
    }
    pts.resize(sum.size());
    for (size_t i = 0; i < sum.size(); ++i) pts[i] = sum[i] / count[i];
  }
  out.after_voxel = pts.size();
  // Radius outlier removal with a hash grid of cell size = radius (neighbours lie in the 27 cells around).
  const double radius = opt.outlier_radius > 0 ? opt.outlier_radius : (opt.voxel > 0 ? 3 * opt.voxel : 0.006);
  if (opt.min_neighbors > 0 && !pts.empty()) {
    std::unordered_map<CellKey, std::vector<uint32_t>, CellHash> grid;
    for (size_t i = 0; i < pts.size(); ++i) grid[cell_of(pts[i], radius)].push_back(uint32_t(i));
    std::vector<Eigen::Vector3d> kept;
    for (size_t i = 0; i < pts.size(); ++i) {
      const CellKey c = cell_of(pts[i], radius);
      int n = 0;
      for (int dz = -1; dz <= 1 && n < opt.min_neighbors; ++dz)
        for (int dy = -1; dy <= 1 && n < opt.min_neighbors; ++dy)
          for (int dx = -1; dx <= 1 && n < opt.min_neighbors; ++dx) {
            auto it = grid.find({c.x + dx, c.y + dy, c.z + dz});
            if (it == grid.end()) continue;
            for (uint32_t j : it->second)
              if (j != i && (pts[j] - pts[i]).squaredNorm() <= radius * radius) ++n;
          }
      if (n >= opt.min_neighbors) kept.push_back(pts[i]);
    }
    pts = std::move(kept);
  }
  out.after_outliers = pts.size();
  if (opt.centre && !pts.empty()) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : pts) c += p;
    c /= double(pts.size());
    for (auto& p : pts) p -= c;
    out.offset = c;
  }
  out.points = std::move(pts);
  return out;
}

PointCloud cloud_from_files(const std::filesystem::path& depth_png, const std::filesystem::path& mask_png,
                            const std::filesystem::path& intrinsics_json, const CloudOptions& opt) {
  CameraIntrinsics K = CameraIntrinsics::load(intrinsics_json);
  std::error_code ec;
  for (const auto& p : {depth_png, mask_png})
    if (!p.empty() && !std::filesystem::is_regular_file(p, ec)) fail_input(p.string(), "image not found");
  cv::Mat d = cv::imread(depth_png.string(), cv::IMREAD_UNCHANGED);
  if (d.empty()) fail_input(depth_png.string(), "cannot decode image");
  if (d.type() != CV_16UC1) fail_input(depth_png.string(), "depth must be a single-channel 16-bit PNG (millimetres)");
  if (d.cols != K.width || d.rows != K.height)
    fail_input(depth_png.string(), "size " + std::to_string(d.cols) + "x" + std::to_string(d.rows) + " differs from the intrinsics' " +
                                       std::to_string(K.width) + "x" + std::to_string(K.height));
  std::vector<uint16_t> depth(size_t(d.rows) * size_t(d.cols));
  for (int r = 0; r < d.rows; ++r)
    for (int c = 0; c < d.cols; ++c) depth[size_t(r) * size_t(d.cols) + size_t(c)] = d.at<uint16_t>(r, c);
  std::vector<uint8_t> mask;
  if (!mask_png.empty()) {
    cv::Mat m = cv::imread(mask_png.string(), cv::IMREAD_GRAYSCALE);
    if (m.empty()) fail_input(mask_png.string(), "cannot decode image");
    if (m.cols != d.cols || m.rows != d.rows) fail_input(mask_png.string(), "mask size differs from the depth image");
    mask.resize(depth.size());
    for (int r = 0; r < m.rows; ++r)
      for (int c = 0; c < m.cols; ++c) mask[size_t(r) * size_t(m.cols) + size_t(c)] = m.at<uint8_t>(r, c);
  }
  return cloud_from_depth(depth, mask, K, opt);
}

void save_xyz(const std::filesystem::path& path, const PointCloud& cloud) {
  std::ostringstream s;
  s.precision(9);
  for (const auto& p : cloud.points) s << p.x() << " " << p.y() << " " << p.z() << "\n";
  write_file_atomic(path, s.str());
}

std::vector<float> render_depth(const TriMesh& mesh, const CameraIntrinsics& K, const Eigen::Isometry3d& T) {
  std::vector<float> depth(size_t(K.width) * size_t(K.height), 0.f);
  std::vector<Eigen::Vector3d> cam(mesh.num_vertices());
  for (size_t i = 0; i < cam.size(); ++i) cam[i] = T * mesh.vertices[i];
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d& a = cam[size_t(tri[0])];
    const Eigen::Vector3d& b = cam[size_t(tri[1])];
    const Eigen::Vector3d& c = cam[size_t(tri[2])];
    if (a.z() <= 1e-6 || b.z() <= 1e-6 || c.z() <= 1e-6) continue;  // behind the camera: not clipped, skipped
    // Exact per-pixel ray/plane intersection inside the projected triangle: depth is exact, not interpolated.
    Eigen::Vector2d pa(K.fx * a.x() / a.z() + K.cx, K.fy * a.y() / a.z() + K.cy);
    Eigen::Vector2d pb(K.fx * b.x() / b.z() + K.cx, K.fy * b.y() / b.z() + K.cy);
    Eigen::Vector2d pc(K.fx * c.x() / c.z() + K.cx, K.fy * c.y() / c.z() + K.cy);
    const double area = (pb - pa).x() * (pc - pa).y() - (pb - pa).y() * (pc - pa).x();
    if (std::abs(area) < 1e-12) continue;
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const int u0 = std::max(0, int(std::floor(std::min({pa.x(), pb.x(), pc.x()})))), u1 = std::min(K.width - 1, int(std::ceil(std::max({pa.x(), pb.x(), pc.x()}))));
    const int v0 = std::max(0, int(std::floor(std::min({pa.y(), pb.y(), pc.y()})))), v1 = std::min(K.height - 1, int(std::ceil(std::max({pa.y(), pb.y(), pc.y()}))));
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) {
        const Eigen::Vector2d q(u, v);  // pixel (u, v) samples the ray through its integer coordinates
        auto edge = [](const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, const Eigen::Vector2d& x) {
          return (p1 - p0).x() * (x - p0).y() - (p1 - p0).y() * (x - p0).x();
        };
        double w0 = edge(pb, pc, q), w1 = edge(pc, pa, q), w2 = edge(pa, pb, q);
        if (area < 0) w0 = -w0, w1 = -w1, w2 = -w2;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const Eigen::Vector3d ray((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
        const double den = n.dot(ray);
        if (std::abs(den) < 1e-15) continue;
        const double z = n.dot(a) / den;  // ray = z * (x', y', 1)
        float& d = depth[size_t(v) * size_t(K.width) + size_t(u)];
        if (z > 0 && (d == 0 || z < d)) d = float(z);
      }
  }
  return depth;
}

void write_depth_png(const std::filesystem::path& path, const std::vector<float>& depth_m, const CameraIntrinsics& K) {
  cv::Mat img(K.height, K.width, CV_16UC1);
  for (int r = 0; r < K.height; ++r)
    for (int c = 0; c < K.width; ++c)
      img.at<uint16_t>(r, c) = uint16_t(std::lround(std::min(65535.0, depth_m[size_t(r) * size_t(K.width) + size_t(c)] / K.depth_scale)));
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) fail_input(path.string(), "cannot encode PNG");
  write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()));
}

void write_mask_png(const std::filesystem::path& path, const std::vector<float>& depth_m, const CameraIntrinsics& K) {
  cv::Mat img(K.height, K.width, CV_8UC1);
  for (int r = 0; r < K.height; ++r)
    for (int c = 0; c < K.width; ++c) img.at<uint8_t>(r, c) = depth_m[size_t(r) * size_t(K.width) + size_t(c)] > 0 ? 255 : 0;
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) fail_input(path.string(), "cannot encode PNG");
  write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()));
}

}  // namespace funco::object
