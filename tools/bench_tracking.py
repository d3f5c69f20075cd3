#!/usr/bin/env python3
"""Benchmark of the camera tracking choices, all on the same frames in one run, one core.

Frames come from ``tests/python/aruco_scenes.py``: overhead scenes at 640x480 rendered with
OpenCV's own marker generator (``cv2.aruco.generateImageMarker``), independent of snake's code.

1. Detection and corner refinement, per scene set (camera height, noise, blur): body markers
   found (of ``5 * scenes``), corner error against the true projection (RMS / max, px) and time
   per frame (ms) for plain ``cv2.aruco.ArucoDetector`` with OpenCV's defaults and
   ``CORNER_REFINE_NONE`` (the baseline), ``CORNER_REFINE_SUBPIX``, ``CORNER_REFINE_CONTOUR``,
   ``MarkerDetector`` (OpenCV defaults + rescue pass + ``refine_corners_by_edges``) and, for
   reference, the detector tuning before issue 20 (threshold windows 7 and 17 px).  The
   first set is the issue's: 6 scenes, camera 1.6 m, 50 mm markers at 40 mm height, blur
   0.7 px, noise 3.
2. Body pose errors (mm, deg) of ``Tracker.measure`` with each refinement on set 1, and the
   time of the whole pipeline per frame.
3. Constant-velocity Kalman filtering of 15 channels (positions, unwrapped headings) of a
   bending robot at 120 Hz with jittered timestamps and 10 % dropped measurements: the
   hand-written vectorised ``ConstantVelocityFilter`` against a bank of ``cv2.KalmanFilter``
   with the same model; RMS error of value and rate, and time per frame.

Usage: python tools/bench_tracking.py [--scenes 30] [--repeat 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))

import aruco_scenes as sc

from snake.hw.tracking.calibration import CameraCalibration
from snake.hw.tracking.detector import (
    Detections,
    MarkerDetector,
    refine_corners_by_edges,
)
from snake.hw.tracking.filters import ConstantVelocityFilter, wrap_angle
from snake.hw.tracking.homography import FloorProjector
from snake.hw.tracking.layout import MarkerLayout
from snake.hw.tracking.tracker import Tracker

DICT = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)


def plain_detector(method: int) -> cv2.aruco.ArucoDetector:
    """OpenCV's default detector with the given corner refinement."""
    p = cv2.aruco.DetectorParameters()
    p.cornerRefinementMethod = method
    return cv2.aruco.ArucoDetector(DICT, p)


def methods() -> dict:
    """name -> detect(gray) -> (ids (N,), corners (N, 4, 2))."""
    out = {}
    for name, m in (("opencv_none", cv2.aruco.CORNER_REFINE_NONE),
                    ("opencv_subpix", cv2.aruco.CORNER_REFINE_SUBPIX),
                    ("opencv_contour", cv2.aruco.CORNER_REFINE_CONTOUR)):
        det = plain_detector(m)

        def run(g, det=det):
            c, i, _ = det.detectMarkers(g)
            if i is None:
                return np.zeros(0, int), np.zeros((0, 4, 2))
            return i.ravel(), np.asarray(c, float).reshape(-1, 4, 2)
        out[name] = run
    none = plain_detector(cv2.aruco.CORNER_REFINE_NONE)

    def edge_only(g):
        c, i, _ = none.detectMarkers(g)
        if i is None:
            return np.zeros(0, int), np.zeros((0, 4, 2))
        return i.ravel(), refine_corners_by_edges(g, np.asarray(c, float).reshape(-1, 4, 2))
    out["opencv_none+edge_fit"] = edge_only
    old = cv2.aruco.DetectorParameters()  # the tuning before issue 20 (windows 7 and 17 px)
    old.adaptiveThreshWinSizeMin, old.adaptiveThreshWinSizeMax = 7, 17
    old.adaptiveThreshWinSizeStep = 10
    old_md = MarkerDetector(parameters=old)

    def previous(g):
        d = old_md.detect(g)
        return d.ids, d.corners
    out["previous_tuning+edge"] = previous
    md = MarkerDetector(expected_ids=(*sc.BODY_IDS, sc.GOAL_ID))

    def snake_md(g):
        d = md.detect(g)
        return d.ids, d.corners
    out["MarkerDetector"] = snake_md
    return out


def scene_sets(n: int) -> list[tuple[str, float, float, float, int]]:
    """(label, camera height m, noise grey levels, blur px, scenes)."""
    return [("issue: 1.6 m, noise 3, blur 0.7", 1.6, 3.0, 0.7, 6),
            ("1.6 m, noise 3, blur 0.7", 1.6, 3.0, 0.7, n),
            ("1.6 m, noise 5, blur 1.0", 1.6, 5.0, 1.0, n),
            ("2.0 m (16 px markers), noise 3, blur 0.7", 2.0, 3.0, 0.7, n),
            ("2.0 m, noise 5, blur 1.0", 2.0, 5.0, 1.0, n)]


def bench_detection(n: int, repeat: int) -> dict:
    """Part 1 and 2; returns the numbers."""
    results: dict = {}
    for label, height, noise, blur, count in scene_sets(n):
        cam = sc.OverheadCamera.default(height=height)
        scenes = sc.overhead_scenes(count, seed=20 if count == 6 else 5)
        frames = [sc.render(cam, s, blur=blur, noise=noise, seed=k) for k, s in enumerate(scenes)]
        row = {}
        print(f"\n{label}: {count} scenes, {5 * count} body markers")
        for name, detect in methods().items():
            found, errs, best = 0, [], np.inf
            for rep in range(repeat):
                t0 = time.perf_counter()
                outs = [detect(f) for f in frames]
                best = min(best, (time.perf_counter() - t0) / len(frames))
                if rep:
                    continue
                for (ids, corners), s in zip(outs, scenes, strict=True):
                    for m in s.markers:
                        k = np.flatnonzero(ids == m.marker_id)
                        if m.marker_id in sc.BODY_IDS and k.size:
                            found += 1
                            errs.append(np.linalg.norm(corners[k[0]] - sc.true_corners(cam, m),
                                                       axis=1))
            e = np.concatenate(errs) if errs else np.array([np.nan])
            r = row[name] = {"found": found, "of": 5 * count,
                             "corner_rms_px": float(np.sqrt(np.mean(e ** 2))),
                             "corner_max_px": float(e.max()), "ms_per_frame": 1e3 * best}
            print(f"  {name:22s} found {found:3d}/{5 * count}  corner rms "
                  f"{r['corner_rms_px']:.3f} px, max {r['corner_max_px']:.2f} px  "
                  f"{1e3 * best:6.2f} ms/frame")
        results[label] = row
    # pose errors through the tracker's back-projection, on the set
    cam = sc.OverheadCamera.default()
    scenes = sc.overhead_scenes(6, seed=20)
    frames = [sc.render(cam, s, seed=k) for k, s in enumerate(scenes)]
    proj = FloorProjector(CameraCalibration(cam.camera_matrix, np.zeros(5), cam.image_size),
                          cam.rotation, cam.translation)
    tracker = Tracker(proj, MarkerLayout())
    pose = {}
    print("\nbody pose error through Tracker.measure (issue set): max position mm, max heading deg")
    for name, detect in methods().items():
        pe, he = [], []
        for f, s in zip(frames, scenes, strict=True):
            ids, corners = detect(f)
            xy, hd = tracker.measure(Detections(np.asarray(ids, int), corners))
            for k, m in enumerate(s.markers[:5]):
                if np.isfinite(xy[k, 0]):
                    pe.append(np.hypot(xy[k, 0] - m.x, xy[k, 1] - m.y))
                    he.append(abs(float(wrap_angle(hd[k] - m.yaw))))
        pose[name] = {"measured": len(pe), "max_mm": 1e3 * max(pe),
                      "rms_mm": 1e3 * float(np.sqrt(np.mean(np.square(pe)))),
                      "max_deg": float(np.rad2deg(max(he)))}
        print(f"  {name:22s} {len(pe):2d} bodies  rms {pose[name]['rms_mm']:.3f} mm, "
              f"max {pose[name]['max_mm']:.3f} mm, max {pose[name]['max_deg']:.3f} deg")
    results["pose_issue_set"] = pose
    # whole pipeline per frame: detection, refinement, back-projection, filter, observation
    best = np.inf
    for _ in range(repeat):
        tr = Tracker(proj, MarkerLayout())
        t0 = time.perf_counter()
        for k, f in enumerate(frames):
            tr.c1_observation(tr.process(f, k / 120).state)
        best = min(best, (time.perf_counter() - t0) / len(frames))
    results["pipeline_ms_per_frame"] = 1e3 * best
    print(f"\nfull pipeline (Tracker.process + c1_observation): {1e3 * best:.2f} ms/frame = "
          f"{1 / best:.0f} frames/s on one core (camera: 120 Hz)")
    return results


class OpenCVFilterBank:
    """The same constant-velocity model with one ``cv2.KalmanFilter`` (2 states) per channel.

    ``dt`` varies per frame, so F and Q are set before every predict; angular channels pass
    ``prediction + wrap(z - prediction)`` so OpenCV's innovation is the wrapped one; a channel
    starts at its first measurement like the hand-written filter.
    """

    def __init__(self, n: int, accel_psd: np.ndarray, meas_std: np.ndarray,
                 angular: np.ndarray) -> None:
        self.kf = []
        for k in range(n):
            f = cv2.KalmanFilter(2, 1, 0, cv2.CV_64F)
            f.measurementMatrix = np.array([[1.0, 0.0]])
            f.measurementNoiseCov = np.array([[meas_std[k] ** 2]])
            self.kf.append(f)
        self.q, self.r, self.angular = accel_psd, meas_std ** 2, angular
        self.started = np.zeros(n, bool)

    def step(self, dt: float, z: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        val, rate = np.zeros(len(self.kf)), np.zeros(len(self.kf))
        for k, f in enumerate(self.kf):
            if self.started[k] and dt > 0:
                q = self.q[k]
                f.transitionMatrix = np.array([[1.0, dt], [0.0, 1.0]])
                f.processNoiseCov = np.array([[q * dt**3 / 3, q * dt**2 / 2],
                                              [q * dt**2 / 2, q * dt]])
                f.predict()
            if mask[k]:
                if not self.started[k]:
                    f.statePost = np.array([[z[k]], [0.0]])
                    f.errorCovPost = np.diag([self.r[k], 1e2 * max(self.r[k], 1e-6) + 1.0])
                    self.started[k] = True
                else:
                    pred = float(f.statePre[0, 0])
                    zk = pred + float(wrap_angle(z[k] - pred)) if self.angular[k] else z[k]
                    f.correct(np.array([[zk]]))
            elif self.started[k]:
                f.statePost = f.statePre.copy()
                f.errorCovPost = f.errorCovPre.copy()
            val[k], rate[k] = f.statePost[0, 0], f.statePost[1, 0]
        return val, rate


def bench_filters(steps: int = 1200, repeat: int = 3) -> dict:
    """Part 3; returns the numbers."""
    rng = np.random.default_rng(3)
    n = 15  # x, y of 5 bodies, 5 headings
    dts = 1 / 120 * (1 + rng.uniform(-0.2, 0.2, steps))
    t = np.cumsum(dts)
    phase = np.arange(5)
    truth = np.zeros((steps, n))
    rates = np.zeros((steps, n))
    w = 2 * np.pi * 0.8
    truth[:, 0:5] = 0.12 * t[:, None] + 0.02 * np.sin(w * t[:, None] - phase)
    rates[:, 0:5] = 0.12 + 0.02 * w * np.cos(w * t[:, None] - phase)
    truth[:, 5:10] = 0.03 * np.cos(w * t[:, None] - phase)
    rates[:, 5:10] = -0.03 * w * np.sin(w * t[:, None] - phase)
    truth[:, 10:15] = 3.0 + 0.4 * np.sin(w * t[:, None] - 1.2 * phase)  # crosses +-pi
    rates[:, 10:15] = 0.4 * w * np.cos(w * t[:, None] - 1.2 * phase)
    std = np.r_[np.full(10, 3e-4), np.full(5, np.deg2rad(0.3))]
    psd = np.r_[np.full(10, 0.5), np.full(5, 100.0)]
    angular = np.r_[np.zeros(10, bool), np.ones(5, bool)]
    z = wrap_angle(truth + rng.normal(0, 1, truth.shape) * std)
    z[:, :10] = truth[:, :10] + rng.normal(0, 1, (steps, 10)) * std[:10]
    mask = rng.random((steps, n)) > 0.1

    def hand():
        f = ConstantVelocityFilter(n, psd, std, angular)
        out = np.zeros((steps, 2, n))
        for k in range(steps):
            f.predict(dts[k] if k else 0.0)
            f.update(z[k], mask[k])
            out[k] = f.value, f.rate
        return out

    def library():
        f = OpenCVFilterBank(n, psd, std, angular)
        out = np.zeros((steps, 2, n))
        for k in range(steps):
            out[k] = f.step(dts[k] if k else 0.0, z[k], mask[k])
        return out

    res = {}
    print(f"\nKalman filters: {n} channels, {steps} frames at ~120 Hz, 10 % dropouts")
    for name, fn in (("hand_written_vectorised", hand), ("cv2.KalmanFilter_bank", library)):
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = fn()
            best = min(best, time.perf_counter() - t0)
        sl = slice(60, None)  # after the start-up transient
        ev = out[sl, 0] - truth[sl]
        ev[:, 10:] = wrap_angle(ev[:, 10:])
        er = out[sl, 1] - rates[sl]
        res[name] = {"pos_rms_mm": 1e3 * float(np.sqrt(np.mean(ev[:, :10] ** 2))),
                     "vel_rms_mm_s": 1e3 * float(np.sqrt(np.mean(er[:, :10] ** 2))),
                     "heading_rms_deg": float(np.rad2deg(np.sqrt(np.mean(ev[:, 10:] ** 2)))),
                     "heading_rate_rms_rad_s": float(np.sqrt(np.mean(er[:, 10:] ** 2))),
                     "us_per_frame": 1e6 * best / steps, "values": out}
        r = res[name]
        print(f"  {name:24s} position {r['pos_rms_mm']:.3f} mm, velocity {r['vel_rms_mm_s']:.2f}"
              f" mm/s, heading {r['heading_rms_deg']:.3f} deg, rate "
              f"{r['heading_rate_rms_rad_s']:.3f} rad/s; {r['us_per_frame']:.1f} us/frame")
    diff = np.abs(res["hand_written_vectorised"].pop("values")
                  - res["cv2.KalmanFilter_bank"].pop("values")).max()
    res["max_abs_difference"] = float(diff)
    ratio = (res["cv2.KalmanFilter_bank"]["us_per_frame"]
             / res["hand_written_vectorised"]["us_per_frame"])
    res["library_time_ratio"] = ratio
    print(f"  largest difference between the two {diff:.2e}; library takes {ratio:.1f}x the time")
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=30, help="scenes per set (the issue set has 6)")
    ap.add_argument("--repeat", type=int, default=3, help="timing passes (best is kept)")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    out = {"detection": bench_detection(args.scenes, args.repeat),
           "filters": bench_filters(repeat=args.repeat)}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
