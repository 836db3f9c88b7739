#include "lowvis/eval/tum.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <tuple>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"

namespace lowvis {
namespace {

namespace fs = std::filesystem;

// The whole text of a regular file; IoError naming the path otherwise.
std::string ReadText(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(path, "no such file (" + what + ")");
  if (!fs::is_regular_file(path, ec)) throw IoError(path, "not a regular file (" + what + ")");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "cannot open " + what);
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) throw IoError(path, "read error (" + what + ")");
  return os.str();
}

// One data line: its 1-based number in the file and its fields.
struct Row {
  size_t line = 0;
  std::vector<std::string> fields;
};

// The TUM tools' tokenisation (associate.read_file_list): ',' and '\t' are
// separators like ' '; lines whose first non-blank character is '#' and blank
// lines are skipped; '\r' of CRLF files is whitespace.
std::vector<Row> SplitRows(const std::string& text) {
  std::vector<Row> rows;
  size_t line_number = 0;
  size_t begin = 0;
  while (begin <= text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    ++line_number;
    Row row;
    row.line = line_number;
    std::string token;
    bool comment = false;
    for (size_t k = begin; k < end; ++k) {
      const char c = text[k];
      if (c == ' ' || c == ',' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        if (!token.empty()) row.fields.push_back(std::move(token));
        token.clear();
        continue;
      }
      if (c == '#' && row.fields.empty() && token.empty()) {
        comment = true;
        break;
      }
      token.push_back(c);
    }
    if (!comment && !token.empty()) row.fields.push_back(std::move(token));
    if (!comment && !row.fields.empty()) rows.push_back(std::move(row));
    if (end == text.size()) break;
    begin = end + 1;
  }
  return rows;
}

std::string Where(const std::string& path, size_t line) { return path + ":" + std::to_string(line); }

// A whole-token number ("nan" and "inf" included, as Python's float()).
double ParseNumber(const std::string& token, const std::string& path, size_t line, const char* what) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end == token.c_str() || *end != '\0' || errno == ERANGE) {
    throw IoError(Where(path, line), std::string("expected a number (") + what + "), got '" + token + "'");
  }
  return v;
}

// transform44 of the TUM tools: the quaternion (x y z w) normalised; a
// (numerically) zero one gives the identity rotation.
Eigen::Quaterniond NormalisedQuaternion(double qx, double qy, double qz, double qw) {
  const double n2 = qx * qx + qy * qy + qz * qz + qw * qw;
  if (n2 < 4.0 * std::numeric_limits<double>::epsilon()) return Eigen::Quaterniond::Identity();
  const double s = 1.0 / std::sqrt(n2);
  return Eigen::Quaterniond(qw * s, qx * s, qy * s, qz * s);
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// "fr1".."fr3" from a name containing "freiburgN" or "frN", the earliest
// occurrence winning; "" when none.
std::string CameraNameIn(const std::string& name) {
  const std::string s = Lower(name);
  size_t best = std::string::npos;
  std::string found;
  for (int n = 1; n <= 3; ++n) {
    for (const std::string& key : {"freiburg" + std::to_string(n), "fr" + std::to_string(n)}) {
      const size_t at = s.find(key);
      // "fr1" must not be followed by another digit ("fr12").
      const size_t after = at + key.size();
      if (at != std::string::npos &&
          (after >= s.size() || !std::isdigit(static_cast<unsigned char>(s[after]))) && at < best) {
        best = at;
        found = "fr" + std::to_string(n);
      }
    }
  }
  return found;
}

// The bag name of a TUM list's "# file: 'rgbd_dataset_freiburg1_xyz.bag'"
// header line, "" when absent or unreadable.
std::string BagNameOfList(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  for (int k = 0; k < 5 && std::getline(in, line); ++k) {
    const size_t at = line.find("# file:");
    if (at != std::string::npos) return line.substr(at + 7);
  }
  return "";
}

PinholeCamera ReadCameraFile(const std::string& path) {
  const std::vector<Row> rows = SplitRows(ReadText(path, "camera file"));
  std::vector<double> v;
  for (const Row& row : rows) {
    for (const std::string& f : row.fields) v.push_back(ParseNumber(f, path, row.line, "camera parameter"));
  }
  if (v.size() != 4 && v.size() != 9) {
    throw IoError(path,
                  "expected 4 or 9 numbers (fx fy cx cy [k1 k2 p1 p2 k3]), got " + std::to_string(v.size()));
  }
  PinholeCamera camera;
  camera.fx = v[0];
  camera.fy = v[1];
  camera.cx = v[2];
  camera.cy = v[3];
  if (v.size() == 9) {
    for (size_t k = 0; k < 5; ++k) camera.distortion[k] = v[4 + k];
  }
  try {
    camera.Validate();
  } catch (const std::invalid_argument& e) {
    throw IoError(path, std::string("invalid camera: ") + e.what());
  }
  return camera;
}

}  // namespace

Trajectory ReadTumTrajectory(const std::string& path) {
  const std::vector<Row> rows = SplitRows(ReadText(path, "trajectory"));
  Trajectory trajectory;
  trajectory.reserve(rows.size());
  for (const Row& row : rows) {
    if (row.fields.size() < 8) {
      throw IoError(
          Where(path, row.line),
          "expected 'timestamp tx ty tz qx qy qz qw', got " + std::to_string(row.fields.size()) + " values");
    }
    double v[8];
    bool has_nan = false;
    for (int k = 0; k < 8; ++k) {
      v[k] = ParseNumber(row.fields[static_cast<size_t>(k)], path, row.line, "pose value");
      has_nan = has_nan || std::isnan(v[k]);
    }
    // read_trajectory: NaN lines and zero quaternions are skipped.
    if (has_nan || (v[4] == 0 && v[5] == 0 && v[6] == 0 && v[7] == 0)) continue;
    if (!std::isfinite(v[0])) throw IoError(Where(path, row.line), "timestamp is not finite");
    StampedPose pose;
    pose.timestamp = v[0];
    pose.world_from_cam = Eigen::Isometry3d::Identity();
    pose.world_from_cam.linear() = NormalisedQuaternion(v[4], v[5], v[6], v[7]).toRotationMatrix();
    pose.world_from_cam.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    trajectory.push_back(pose);
  }
  // Sorted by time; of repeated timestamps the last line wins (a Python dict).
  std::stable_sort(trajectory.begin(), trajectory.end(), [](const StampedPose& a, const StampedPose& b) {
    return a.timestamp < b.timestamp;
  });
  Trajectory unique;
  unique.reserve(trajectory.size());
  for (size_t i = 0; i < trajectory.size(); ++i) {
    if (i + 1 < trajectory.size() && trajectory[i + 1].timestamp == trajectory[i].timestamp) continue;
    unique.push_back(trajectory[i]);
  }
  return unique;
}

std::string FormatTumTrajectory(const Trajectory& trajectory) {
  std::string out;
  char line[256];
  for (const StampedPose& p : trajectory) {
    const Eigen::Vector3d t = p.world_from_cam.translation();
    const Eigen::Quaterniond q(p.world_from_cam.rotation());
    std::snprintf(line,
                  sizeof(line),
                  "%.6f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n",
                  p.timestamp,
                  t.x(),
                  t.y(),
                  t.z(),
                  q.x(),
                  q.y(),
                  q.z(),
                  q.w());
    out += line;
  }
  return out;
}

std::vector<TimedFile> ReadTumFileList(const std::string& path) {
  const std::vector<Row> rows = SplitRows(ReadText(path, "file list"));
  std::vector<TimedFile> files;
  files.reserve(rows.size());
  for (const Row& row : rows) {
    if (row.fields.size() < 2) {
      throw IoError(Where(path, row.line), "expected 'timestamp filename', got '" + row.fields[0] + "'");
    }
    TimedFile f;
    f.timestamp = ParseNumber(row.fields[0], path, row.line, "timestamp");
    if (!std::isfinite(f.timestamp)) throw IoError(Where(path, row.line), "timestamp is not finite");
    f.path = row.fields[1];
    files.push_back(std::move(f));
  }
  return files;
}

std::vector<std::pair<size_t, size_t>> AssociateTimestamps(const std::vector<double>& a,
                                                           const std::vector<double>& b,
                                                           double offset,
                                                           double max_difference) {
  LOWVIS_CHECK_ARG(std::isfinite(offset), "offset", "a finite value", offset);
  LOWVIS_CHECK_ARG(std::isfinite(max_difference) && max_difference >= 0,
                   "max_difference",
                   "a finite value >= 0",
                   max_difference);
  // b's indices by value, to visit only the b within max_difference of a.
  std::vector<size_t> b_order(b.size());
  std::iota(b_order.begin(), b_order.end(), size_t{0});
  std::sort(b_order.begin(), b_order.end(), [&](size_t x, size_t y) {
    return b[x] < b[y] || (b[x] == b[y] && x < y);
  });
  struct Candidate {
    double diff;
    size_t i, j;
  };
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < a.size(); ++i) {
    // b + offset in (a - max_difference, a + max_difference), widened by a hair
    // for rounding; the exact test below decides.
    const double slack = 1e-9 * (1 + std::abs(a[i]));
    const double lo = a[i] - offset - max_difference - slack;
    const double hi = a[i] - offset + max_difference + slack;
    auto it =
        std::lower_bound(b_order.begin(), b_order.end(), lo, [&](size_t j, double v) { return b[j] < v; });
    for (; it != b_order.end() && b[*it] <= hi; ++it) {
      const double diff = std::abs(a[i] - (b[*it] + offset));  // associate.py's expression
      if (diff < max_difference) candidates.push_back({diff, i, *it});
    }
  }
  // associate.py sorts (diff, a, b) tuples: ties go to the smaller a, then b.
  std::sort(candidates.begin(), candidates.end(), [&](const Candidate& x, const Candidate& y) {
    return std::tie(x.diff, a[x.i], b[x.j], x.i, x.j) < std::tie(y.diff, a[y.i], b[y.j], y.i, y.j);
  });
  std::vector<char> used_a(a.size(), 0), used_b(b.size(), 0);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const Candidate& c : candidates) {
    if (used_a[c.i] || used_b[c.j]) continue;
    used_a[c.i] = used_b[c.j] = 1;
    matches.emplace_back(c.i, c.j);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

PinholeCamera TumCamera(const std::string& name) {
  const std::string n = Lower(name);
  PinholeCamera c;
  c.width = 640;
  c.height = 480;
  if (n == "fr1" || n == "freiburg1") {
    c.fx = 517.306408, c.fy = 516.469215, c.cx = 318.643040, c.cy = 255.313989;
    c.distortion = {0.262383, -0.953104, -0.005358, 0.002628, 1.163314};
  } else if (n == "fr2" || n == "freiburg2") {
    c.fx = 520.908620, c.fy = 521.007327, c.cx = 325.141442, c.cy = 249.701764;
    c.distortion = {0.231222, -0.784899, -0.003257, -0.000105, 0.917205};
  } else if (n == "fr3" || n == "freiburg3") {
    c.fx = 535.4, c.fy = 539.2, c.cx = 320.1, c.cy = 247.6;
  } else if (n == "ros") {
    c.fx = 525.0, c.fy = 525.0, c.cx = 319.5, c.cy = 239.5;
  } else {
    ThrowBadArgument("camera", "fr1, fr2, fr3 or ros", "'" + name + "'");
  }
  return c;
}

PinholeCamera ResolveTumCamera(const std::string& camera, const std::string& sequence_dir) {
  if (!camera.empty()) {
    const std::string n = Lower(camera);
    if (n == "fr1" || n == "fr2" || n == "fr3" || n == "ros" || n == "freiburg1" || n == "freiburg2" ||
        n == "freiburg3") {
      return TumCamera(n);
    }
    std::error_code ec;
    if (!fs::exists(camera, ec)) {
      throw IoError(
          camera,
          "no such camera file (expected fr1, fr2, fr3, ros or a file 'fx fy cx cy [k1 k2 p1 p2 k3]')");
    }
    return ReadCameraFile(camera);
  }
  fs::path dir(sequence_dir);
  if (dir.filename().empty()) dir = dir.parent_path();  // "seq/" -> "seq"
  // A sequence that ships its calibration (lowvis make-rgbd writes camera.txt).
  std::error_code ec;
  if (!sequence_dir.empty() && fs::is_regular_file(dir / "camera.txt", ec)) {
    return ReadCameraFile((dir / "camera.txt").string());
  }
  std::string name = CameraNameIn(dir.filename().string());
  if (name.empty()) name = CameraNameIn(BagNameOfList((dir / "rgb.txt").string()));
  return TumCamera(name.empty() ? "fr1" : name);
}

RgbdSequence OpenTumSequence(const std::string& dir, const std::string& camera, double max_difference) {
  LOWVIS_CHECK_ARG(std::isfinite(max_difference) && max_difference >= 0,
                   "max_difference",
                   "a finite value >= 0",
                   max_difference);
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw IoError(dir, "no such sequence folder");
  if (!fs::is_directory(dir, ec)) throw IoError(dir, "not a folder (expected a TUM sequence folder)");
  const fs::path root(dir);
  const std::string rgb_list = (root / "rgb.txt").string();
  const std::string depth_list = (root / "depth.txt").string();
  const std::vector<TimedFile> rgb = ReadTumFileList(rgb_list);
  const std::vector<TimedFile> depth = ReadTumFileList(depth_list);
  if (rgb.empty()) throw IoError(rgb_list, "lists no images");
  if (depth.empty()) throw IoError(depth_list, "lists no depth maps");
  RgbdSequence seq;
  seq.dir = dir;
  seq.camera = ResolveTumCamera(camera, dir);
  std::vector<double> rgb_t, depth_t;
  for (const TimedFile& f : rgb) rgb_t.push_back(f.timestamp);
  for (const TimedFile& f : depth) depth_t.push_back(f.timestamp);
  // associate.py rgb.txt depth.txt: rgb first, depth second.
  const std::vector<std::pair<size_t, size_t>> pairs = AssociateTimestamps(rgb_t, depth_t, 0, max_difference);
  if (pairs.empty()) {
    throw IoError(dir, "no rgb/depth pair closer than " + std::to_string(max_difference) + " s");
  }
  for (const auto& [i, j] : pairs) {
    RgbdFrameFiles f;
    f.rgb_timestamp = rgb[i].timestamp;
    f.depth_timestamp = depth[j].timestamp;
    f.rgb_path = fs::path(rgb[i].path).is_absolute() ? rgb[i].path : (root / rgb[i].path).string();
    f.depth_path = fs::path(depth[j].path).is_absolute() ? depth[j].path : (root / depth[j].path).string();
    seq.frames.push_back(std::move(f));
  }
  std::sort(seq.frames.begin(), seq.frames.end(), [](const RgbdFrameFiles& x, const RgbdFrameFiles& y) {
    return x.rgb_timestamp < y.rgb_timestamp;
  });
  const std::string gt = (root / "groundtruth.txt").string();
  if (fs::exists(gt, ec)) seq.groundtruth = ReadTumTrajectory(gt);
  return seq;
}

RgbdImages LoadTumFrame(const RgbdFrameFiles& frame, double depth_scale) {
  LOWVIS_CHECK_ARG(
      std::isfinite(depth_scale) && depth_scale > 0, "depth_scale", "a finite value > 0", depth_scale);
  RgbdImages out;
  out.bgr = ReadImage(frame.rgb_path, cv::IMREAD_COLOR);
  const cv::Mat raw = ReadImage(frame.depth_path, cv::IMREAD_UNCHANGED);
  if (raw.type() != CV_16UC1) {
    throw IoError(frame.depth_path,
                  "expected a 16-bit single-channel depth PNG (value / " + std::to_string(depth_scale) +
                      " = metres), got " + TypeName(raw.type()));
  }
  if (raw.size() != out.bgr.size()) {
    throw IoError(frame.depth_path,
                  "depth is " + std::to_string(raw.cols) + "x" + std::to_string(raw.rows) + " but " +
                      frame.rgb_path + " is " + std::to_string(out.bgr.cols) + "x" +
                      std::to_string(out.bgr.rows));
  }
  raw.convertTo(out.depth_m, CV_32F, 1.0 / depth_scale);  // 0 stays 0 = no depth
  return out;
}

}  // namespace lowvis
