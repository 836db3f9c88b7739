#include "lowvis/eval/yorkurban.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>

#include "lowvis/core/error.h"
#include "lowvis/eval/text_rows.h"

namespace lowvis {
namespace {

namespace fs = std::filesystem;
using internal::NumericRow;
using internal::ThrowAtLine;

void RequireFile(const fs::path& path, const std::string& what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw IoError(path.string(), "missing " + what);
  }
}

void RequireColumns(const std::string& path, const NumericRow& row, size_t columns,
                    const std::string& what) {
  if (row.values.size() != columns) {
    ThrowAtLine(path, row.line_number,
                "expected " + std::to_string(columns) + " numbers (" + what + "), got " +
                    std::to_string(row.values.size()));
  }
}

YorkUrbanCamera ReadCamera(const std::string& path) {
  const std::vector<NumericRow> rows = internal::ReadNumericRows(path);
  if (rows.size() != 1) {
    throw IoError(path, "expected one row 'fx fy cx cy', got " + std::to_string(rows.size()) +
                            " numeric rows");
  }
  RequireColumns(path, rows[0], 4, "fx fy cx cy");
  const std::vector<double>& v = rows[0].values;
  if (!(v[0] > 0) || !(v[1] > 0)) {
    ThrowAtLine(path, rows[0].line_number, "focal lengths must be positive");
  }
  return YorkUrbanCamera{v[0], v[1], v[2], v[3]};
}

std::vector<LabelledSegment> ReadLines(const std::string& path) {
  std::vector<LabelledSegment> segments;
  for (const NumericRow& row : internal::ReadNumericRows(path)) {
    RequireColumns(path, row, 5, "x1 y1 x2 y2 vp_association");
    const double label = row.values[4];
    if (label != std::floor(label) || label < 1 || label > 3) {
      ThrowAtLine(path, row.line_number, "vp_association must be 1, 2 or 3");
    }
    LabelledSegment s;
    s.segment.x0 = static_cast<float>(row.values[0]);
    s.segment.y0 = static_cast<float>(row.values[1]);
    s.segment.x1 = static_cast<float>(row.values[2]);
    s.segment.y1 = static_cast<float>(row.values[3]);
    s.vp = static_cast<int>(label) - 1;
    segments.push_back(s);
  }
  return segments;
}

cv::Vec3d UnitDirection(const std::string& path, const NumericRow& row) {
  RequireColumns(path, row, 3, "x y z");
  const cv::Vec3d d(row.values[0], row.values[1], row.values[2]);
  const double n = cv::norm(d);
  if (!(n > 1e-9)) ThrowAtLine(path, row.line_number, "zero VP direction");
  return d / n;
}

void ReadVps(const std::string& path, YorkUrbanImage* image) {
  const std::vector<NumericRow> rows = internal::ReadNumericRows(path);
  if (rows.size() != 7) {
    throw IoError(path, "expected 7 numeric rows (3 VP directions, std errors, 3 orthogonalised "
                        "directions), got " + std::to_string(rows.size()));
  }
  for (int i = 0; i < 3; ++i) image->vp_directions[i] = UnitDirection(path, rows[i]);
  RequireColumns(path, rows[3], 3, "vp_std_error");
  for (int i = 0; i < 3; ++i) image->vp_std_error[i] = rows[3].values[i];
  for (int i = 0; i < 3; ++i) image->vp_orthogonal[i] = UnitDirection(path, rows[4 + i]);
}

}  // namespace

YorkUrbanDataset LoadYorkUrban(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IoError(dir, "YorkUrban folder not found");
  const fs::path root(dir);
  const fs::path text = root / "text_export";
  const fs::path camera_path = text / "camera.txt";
  RequireFile(camera_path, "camera intrinsics file");

  YorkUrbanDataset dataset;
  dataset.root = dir;
  dataset.camera = ReadCamera(camera_path.string());

  std::vector<std::string> names;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    std::error_code dir_ec;
    if (!name.empty() && name[0] == 'P' && it->is_directory(dir_ec)) names.push_back(name);
  }
  if (ec) throw IoError(dir, "cannot list folder: " + ec.message());
  if (names.empty()) throw IoError(dir, "no P* image folders");
  std::sort(names.begin(), names.end());

  dataset.images.reserve(names.size());
  for (const std::string& name : names) {
    YorkUrbanImage image;
    image.name = name;
    const fs::path jpg = root / name / (name + ".jpg");
    const fs::path lines = text / (name + "_lines.txt");
    const fs::path vps = text / (name + "_vp.txt");
    RequireFile(jpg, "image");
    RequireFile(lines, "labelled segments file");
    RequireFile(vps, "vanishing points file");
    image.image_path = jpg.string();
    image.segments = ReadLines(lines.string());
    ReadVps(vps.string(), &image);
    dataset.images.push_back(std::move(image));
  }
  return dataset;
}

std::vector<Segment> GroundTruthSegments(const YorkUrbanImage& image) {
  std::vector<Segment> out;
  out.reserve(image.segments.size());
  for (const LabelledSegment& s : image.segments) out.push_back(s.segment);
  return out;
}

cv::Vec3d VpToImageHomogeneous(const cv::Vec3d& d, const YorkUrbanCamera& cam) {
  return cv::Vec3d(cam.cx * d[2] + cam.fx * d[0], cam.cy * d[2] - cam.fy * d[1], d[2]);
}

std::optional<cv::Point2d> ProjectVp(const cv::Vec3d& d, const YorkUrbanCamera& cam) {
  if (!(std::abs(d[2]) > 1e-12 * cv::norm(d))) return std::nullopt;
  const cv::Vec3d h = VpToImageHomogeneous(d, cam);
  return cv::Point2d(h[0] / h[2], h[1] / h[2]);
}

double SegmentVpAngleDeg(const Segment& segment, const cv::Vec3d& vp_h) {
  const double dx = double{segment.x1} - segment.x0;
  const double dy = double{segment.y1} - segment.y0;
  const double mx = 0.5 * (double{segment.x0} + segment.x1);
  const double my = 0.5 * (double{segment.y0} + segment.y1);
  // Direction from the midpoint towards the VP, valid for w == 0 too.
  const double vx = vp_h[0] - vp_h[2] * mx;
  const double vy = vp_h[1] - vp_h[2] * my;
  const double cross = std::abs(dx * vy - dy * vx);
  const double dot = std::abs(dx * vx + dy * vy);
  if (cross == 0 && dot == 0) return 90.0;
  return std::atan2(cross, dot) * 180.0 / CV_PI;
}

int VerticalVpIndex(const std::array<cv::Vec3d, 3>& directions) {
  int best = 0;
  for (int i = 1; i < 3; ++i) {
    if (std::abs(directions[i][1]) > std::abs(directions[best][1])) best = i;
  }
  return best;
}

cv::Vec3d GroundTruthHorizon(const YorkUrbanImage& image, const YorkUrbanCamera& cam,
                             bool use_orthogonal) {
  const std::array<cv::Vec3d, 3>& dirs = use_orthogonal ? image.vp_orthogonal : image.vp_directions;
  const int vertical = VerticalVpIndex(dirs);
  cv::Vec3d p[2];
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    if (i == vertical) continue;
    const cv::Vec3d h = VpToImageHomogeneous(dirs[i], cam);
    const double norm = cv::norm(h);
    p[n++] = norm > 0 ? h / norm : h;
  }
  cv::Vec3d line = p[0].cross(p[1]);
  const double ab = std::hypot(line[0], line[1]);
  if (!(ab > 1e-12 * cv::norm(line))) return cv::Vec3d(0, 0, 1);
  line /= ab;
  if (line[1] < 0 || (line[1] == 0 && line[0] < 0)) line = -line;
  return line;
}

}  // namespace lowvis
