#!/usr/bin/python3
"""Independent numpy reference of the TUM RGB-D tools' ATE and RPE.

Written from ../shared/docs/SLAM_VPR.md §2 (associate.py, evaluate_ate.py,
evaluate_rpe.py --fixed_delta), not from lowvis' C++ code and not copied from
the tools. It serves as the source of the figures in
src/lowvis/eval/tum_data_test.cc.

Usage (Debian's python with python3-numpy):
  /usr/bin/python3 scripts/tum_reference.py GROUNDTRUTH.txt ESTIMATE.txt \
      [--offset S] [--max-difference S] [--delta D --delta-unit s|m|rad|deg|f]...

Prints the ATE and, for each --delta/--delta-unit (default: 1 s and 1 f),
the RPE statistics with 10 decimals.
"""
import argparse
import math
import sys

import numpy as np


def read_rows(path):
    """Lines of numbers; ',' and tab are spaces; '#' lines and blanks skipped."""
    rows = {}
    with open(path, "r", newline="") as f:
        text = f.read()
    for raw in text.replace("\r", "").split("\n"):
        line = raw.replace(",", " ").replace("\t", " ").strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) < 2:
            continue
        rows[float(parts[0])] = parts[1:]  # a later equal stamp wins
    return rows


def read_poses(path):
    """{stamp: 4x4 world_from_cam}; NaN lines and zero quaternions dropped."""
    poses = {}
    for stamp, values in read_rows(path).items():
        v = [float(x) for x in values[:7]]
        if len(v) < 7 or any(math.isnan(x) for x in v) or math.isnan(stamp):
            continue
        tx, ty, tz, qx, qy, qz, qw = v
        if qx == 0 and qy == 0 and qz == 0 and qw == 0:
            continue
        q = np.array([qw, qx, qy, qz])
        n = np.linalg.norm(q)
        w, x, y, z = q / n
        rot = np.array([
            [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
        ])
        m = np.eye(4)
        m[:3, :3] = rot
        m[:3, 3] = [tx, ty, tz]
        poses[stamp] = m
    return poses


def associate(first, second, offset, max_difference):
    """Greedy by smallest |a - (b + offset)| (strict <), then sorted by a."""
    a = np.array(sorted(first))
    b = np.array(sorted(second))
    candidates = []
    for ta in a:
        # only b with |ta - (tb + offset)| < max_difference can qualify
        lo = np.searchsorted(b, ta - offset - max_difference - 1e-6, side="left")
        hi = np.searchsorted(b, ta - offset + max_difference + 1e-6, side="right")
        for tb in b[lo:hi]:
            d = abs(ta - (tb + offset))
            if d < max_difference:
                candidates.append((d, ta, tb))
    candidates.sort()
    taken_a, taken_b, pairs = set(), set(), []
    for d, ta, tb in candidates:
        if ta in taken_a or tb in taken_b:
            continue
        taken_a.add(ta)
        taken_b.add(tb)
        pairs.append((ta, tb))
    pairs.sort()
    return pairs


def stats(e):
    e = np.asarray(e, dtype=float)
    return {
        "rmse": float(np.sqrt(np.mean(e * e))),
        "mean": float(np.mean(e)),
        "median": float(np.median(e)),
        "std": float(np.std(e)),
        "min": float(np.min(e)),
        "max": float(np.max(e)),
    }


def ate(gt, est, offset, max_difference):
    pairs = associate(gt, est, offset, max_difference)
    p_gt = np.array([gt[a][:3, 3] for a, _ in pairs]).T   # 3 x N
    p_est = np.array([est[b][:3, 3] for _, b in pairs]).T
    mu_gt = p_gt.mean(axis=1, keepdims=True)
    mu_est = p_est.mean(axis=1, keepdims=True)
    # Kabsch without scale: rotation taking centred est onto centred gt.
    h = (p_gt - mu_gt) @ (p_est - mu_est).T            # = W^T of the tool
    u, _, vt = np.linalg.svd(h)
    d = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        d[2, 2] = -1
    r = u @ d @ vt
    t = mu_gt - r @ mu_est
    err = np.linalg.norm(r @ p_est + t - p_gt, axis=0)
    out = stats(err)
    out["pairs"] = len(pairs)
    return out


def closest(sorted_values, t):
    """Index of the value nearest t (the lower index on an exact tie)."""
    return int(np.argmin(np.abs(sorted_values - t)))


def angle_of(m):
    return math.acos(max(-1.0, min(1.0, (np.trace(m[:3, :3]) - 1) / 2)))


def rpe(gt, est, delta, unit, offset):
    ts_gt = np.array(sorted(gt))
    ts_est = np.array(sorted(est))
    est_m = [est[t] for t in ts_est]
    n = len(ts_est)
    if unit == "s":
        index = ts_est.copy()
    elif unit == "f":
        index = np.arange(n, dtype=float)
    else:
        steps = [0.0]
        for k in range(n - 1):
            motion = np.linalg.inv(est_m[k + 1]) @ est_m[k]
            if unit == "m":
                steps.append(float(np.linalg.norm(motion[:3, 3])))
            elif unit == "rad":
                steps.append(angle_of(motion))
            elif unit == "deg":
                steps.append(math.degrees(angle_of(motion)))
            else:
                raise ValueError(unit)
        index = np.cumsum(steps)
    pairs = []
    for i in range(n):
        j = closest(index, index[i] + delta)
        if j != n - 1:
            pairs.append((i, j))
    if len(pairs) > 10000:
        sys.exit("more than 10000 pairs: the subsampling is random, not a reference")
    limit = 2 * np.median(np.diff(ts_gt))
    trans, rot = [], []
    for i, j in pairs:
        g0 = closest(ts_gt, ts_est[i] + offset)
        g1 = closest(ts_gt, ts_est[j] + offset)
        if abs(ts_gt[g0] - (ts_est[i] + offset)) > limit or abs(ts_gt[g1] - (ts_est[j] + offset)) > limit:
            continue
        rel_est = np.linalg.inv(est_m[j]) @ est_m[i]
        rel_gt = np.linalg.inv(gt[ts_gt[g1]]) @ gt[ts_gt[g0]]
        e = np.linalg.inv(rel_est) @ rel_gt
        trans.append(float(np.linalg.norm(e[:3, 3])))
        rot.append(math.degrees(angle_of(e)))
    t = stats(trans)
    r = stats(rot)
    return {"pairs": len(trans), "trans": t, "rot": r}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("groundtruth")
    p.add_argument("estimate")
    p.add_argument("--offset", type=float, default=0.0)
    p.add_argument("--max-difference", type=float, default=0.02)
    p.add_argument("--delta", type=float, action="append")
    p.add_argument("--delta-unit", action="append")
    a = p.parse_args()
    deltas = a.delta or [1.0, 1.0]
    units = a.delta_unit or ["s", "f"]
    if len(deltas) != len(units):
        sys.exit("give as many --delta as --delta-unit")
    gt = read_poses(a.groundtruth)
    est = read_poses(a.estimate)
    r = ate(gt, est, a.offset, a.max_difference)
    print("ate.pairs %d" % r["pairs"])
    for k in ("rmse", "mean", "median", "std", "min", "max"):
        print("ate.%s %.10f" % (k, r[k]))
    for d, u in zip(deltas, units):
        q = rpe(gt, est, d, u, a.offset)
        tag = "rpe_%g%s" % (d, u)
        print("%s.pairs %d" % (tag, q["pairs"]))
        for k in ("rmse", "mean", "median", "max"):
            print("%s.trans_%s %.10f" % (tag, k, q["trans"][k]))
        for k in ("rmse", "mean", "median", "max"):
            print("%s.rot_%s_deg %.10f" % (tag, k, q["rot"][k]))


if __name__ == "__main__":
    main()
