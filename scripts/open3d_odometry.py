#!/usr/bin/python3
"""Open3D RGB-D odometry baseline on a TUM sequence, written as a TUM trajectory.

Frame-to-frame odometry with open3d.pipelines.odometry.compute_rgbd_odometry and
the hybrid photometric + geometric term (RGBDOdometryJacobianFromHybridTerm,
Park et al., ICCV 2017), so that `lowvis slam eval OUT.txt groundtruth.txt`
compares it with lowvis on the same frames.

  /usr/bin/python3 scripts/open3d_odometry.py SEQUENCE_DIR OUT.txt [--camera fr1|fr2|fr3|ros]
      [--max-difference 0.02] [--depth-trunc 4.0] [--max-frames N] [--force]

- Frames: rgb.txt and depth.txt associated as the TUM tools' associate.py does
  it (greedy by smallest |dt|, |dt| < 0.02 s); each pose is stamped with the rgb
  timestamp. The first pose is the identity (ATE aligns the trajectories).
- Intrinsics: fr1/fr2/fr3 (TUM calibration) or ros (525/525/319.5/239.5),
  chosen from the folder name (freiburg1, fr1, ...; fr1 when none matches)
  unless --camera is given. Open3D's pinhole model has no distortion, so the
  distortion coefficients are ignored, as Open3D's own TUM examples do.
- Depth: 16-bit PNG, value / 5000 = metres, 0 = no depth, truncated at
  --depth-trunc metres; Open3D's default OdometryOption otherwise.
- Each frame is registered to the previous one, initialised with the last
  motion (constant velocity). When Open3D reports failure, the last motion is
  kept as the frame's motion and the failure is counted; the count is printed.

Needs Debian's python3-open3d and python3-numpy (scripts/setup.sh).
"""
import argparse
import os
import re
import sys
import time

import numpy as np

try:
    import open3d as o3d
except ImportError:  # pragma: no cover
    sys.exit("open3d_odometry.py: needs python3-open3d (apt-get install python3-open3d) and /usr/bin/python3")

CAMERAS = {
    "fr1": (517.306408, 516.469215, 318.643040, 255.313989),
    "fr2": (520.908620, 521.007327, 325.141442, 249.701764),
    "fr3": (535.4, 539.2, 320.1, 247.6),
    "ros": (525.0, 525.0, 319.5, 239.5),
}


def read_list(path):
    """(timestamp, file) rows of rgb.txt / depth.txt; '#' lines and blanks skipped."""
    if not os.path.isfile(path):
        sys.exit("open3d_odometry.py: %s: no such file" % path)
    rows = []
    with open(path, "r", newline="") as f:
        for number, raw in enumerate(f.read().replace("\r", "").split("\n"), 1):
            line = raw.replace(",", " ").replace("\t", " ").strip()
            if not line or line.startswith("#"):
                continue
            parts = line.split()
            if len(parts) < 2:
                sys.exit("open3d_odometry.py: %s:%d: expected 'timestamp filename'" % (path, number))
            rows.append((float(parts[0]), parts[1]))
    return rows


def associate(first, second, max_difference):
    """Index pairs, greedy by smallest |a - b| (strict <), sorted by the first."""
    b_times = np.array([t for t, _ in second])
    order = np.argsort(b_times, kind="stable")
    sorted_b = b_times[order]
    candidates = []
    for i, (ta, _) in enumerate(first):
        lo = np.searchsorted(sorted_b, ta - max_difference, side="left")
        hi = np.searchsorted(sorted_b, ta + max_difference, side="right")
        for k in range(max(0, lo - 1), min(len(sorted_b), hi + 1)):
            j = int(order[k])
            d = abs(ta - b_times[j])
            if d < max_difference:
                candidates.append((d, ta, b_times[j], i, j))
    candidates.sort()
    used_a, used_b, pairs = set(), set(), []
    for _, _, _, i, j in candidates:
        if i in used_a or j in used_b:
            continue
        used_a.add(i)
        used_b.add(j)
        pairs.append((i, j))
    pairs.sort()
    return pairs


def camera_from_folder(sequence_dir):
    name = os.path.basename(os.path.normpath(sequence_dir)).lower()
    best = None
    for n in (1, 2, 3):
        for key in ("freiburg%d" % n, "fr%d" % n):
            m = re.search(key + r"(?!\d)", name)
            if m and (best is None or m.start() < best[0]):
                best = (m.start(), "fr%d" % n)
    return best[1] if best else "fr1"


def quaternion_xyzw(r):
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = np.trace(r)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    return q / np.linalg.norm(q)


def load_rgbd(rgb_path, depth_path, depth_trunc):
    for p in (rgb_path, depth_path):
        if not os.path.isfile(p):
            sys.exit("open3d_odometry.py: %s: no such file" % p)
    color = o3d.io.read_image(rgb_path)
    depth = o3d.io.read_image(depth_path)
    d = np.asarray(depth)
    if d.dtype != np.uint16 or d.ndim != 2:
        sys.exit("open3d_odometry.py: %s: expected a 16-bit single-channel depth PNG, got %s %s"
                 % (depth_path, d.dtype, d.shape))
    c = np.asarray(color)
    if c.shape[:2] != d.shape:
        sys.exit("open3d_odometry.py: %s: depth is %dx%d but %s is %dx%d"
                 % (depth_path, d.shape[1], d.shape[0], rgb_path, c.shape[1], c.shape[0]))
    return o3d.geometry.RGBDImage.create_from_color_and_depth(
        color, depth, depth_scale=5000.0, depth_trunc=depth_trunc, convert_rgb_to_intensity=True)


def main():
    p = argparse.ArgumentParser(description="Open3D RGB-D odometry (hybrid term) on a TUM sequence")
    p.add_argument("sequence_dir")
    p.add_argument("out")
    p.add_argument("--camera", choices=sorted(CAMERAS), help="intrinsics (default: from the folder name)")
    p.add_argument("--max-difference", type=float, default=0.02, help="rgb/depth association window (s)")
    p.add_argument("--depth-trunc", type=float, default=4.0, help="ignore depth beyond this (m)")
    p.add_argument("--max-frames", type=int, default=0, help="stop after N frames (0 = all)")
    p.add_argument("--force", action="store_true", help="replace OUT")
    a = p.parse_args()
    if os.path.exists(a.out) and not a.force:
        sys.exit("open3d_odometry.py: %s: exists (pass --force to replace it)" % a.out)

    rgb = read_list(os.path.join(a.sequence_dir, "rgb.txt"))
    depth = read_list(os.path.join(a.sequence_dir, "depth.txt"))
    pairs = associate(rgb, depth, a.max_difference)
    if a.max_frames > 0:
        pairs = pairs[: a.max_frames]
    if not pairs:
        sys.exit("open3d_odometry.py: %s: no rgb/depth pair within %g s" % (a.sequence_dir, a.max_difference))
    camera = a.camera or camera_from_folder(a.sequence_dir)
    fx, fy, cx, cy = CAMERAS[camera]
    first = load_rgbd(os.path.join(a.sequence_dir, rgb[pairs[0][0]][1]),
                      os.path.join(a.sequence_dir, depth[pairs[0][1]][1]), a.depth_trunc)
    height, width = np.asarray(first.depth).shape
    intrinsic = o3d.camera.PinholeCameraIntrinsic(width, height, fx, fy, cx, cy)
    option = o3d.pipelines.odometry.OdometryOption()
    jacobian = o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm()

    world_from_cam = np.eye(4)
    motion = np.eye(4)  # prev_from_cur of the last frame
    poses = [(rgb[pairs[0][0]][0], world_from_cam.copy())]
    failures = []
    previous = first
    start = time.time()
    for n, (i, j) in enumerate(pairs[1:], 1):
        current = load_rgbd(os.path.join(a.sequence_dir, rgb[i][1]),
                            os.path.join(a.sequence_dir, depth[j][1]), a.depth_trunc)
        # source = current, target = previous: the result maps current-camera
        # points into the previous camera (prev_from_cur).
        ok, prev_from_cur, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
            current, previous, intrinsic, motion, jacobian, option)
        if ok:
            motion = np.asarray(prev_from_cur)
        else:
            failures.append(n)  # keep the last motion
        world_from_cam = world_from_cam @ motion
        poses.append((rgb[i][0], world_from_cam.copy()))
        previous = current
        if n % 50 == 0:
            sys.stderr.write("open3d_odometry.py: %d/%d frames, %d failed\n" % (n + 1, len(pairs), len(failures)))
    elapsed = time.time() - start

    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        f.write("# Open3D %s RGB-D odometry (hybrid term, frame to frame) of %s, camera %s\n"
                % (o3d.__version__, a.sequence_dir, camera))
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        for t, m in poses:
            q = quaternion_xyzw(m[:3, :3])
            f.write("%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n" % (t, m[0, 3], m[1, 3], m[2, 3], q[0], q[1], q[2], q[3]))
    os.replace(tmp, a.out)
    print("%s: %d poses, %d odometry failures%s, %.1f s (%.1f fps), camera %s"
          % (a.out, len(poses), len(failures), (" (frames %s)" % ",".join(map(str, failures[:20])) if failures else ""),
             elapsed, (len(poses) - 1) / max(elapsed, 1e-9), camera))


if __name__ == "__main__":
    main()
