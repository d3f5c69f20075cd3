#!/usr/bin/env python3
"""Benchmark of the camera tracking pipeline at 640x480 on one core, in one run.

Measures, on the same rendered frames (a moving, bending robot, goal and 4 floor markers;
sensor noise 3 grey levels + 0.7 px blur, i.e. a decent webcam):
  1. plain ``cv2.aruco.ArucoDetector`` with OpenCV's default parameters (the baseline),
  2. ``MarkerDetector`` detection only (tuned thresholds, edge refinement off),
  3. ``MarkerDetector`` with the edge-based corner refinement (what the tracker uses),
  4. the full pipeline ``Tracker.process`` + ``c1_observation`` (detection, refinement,
     floor back-projection, Kalman filter, observation).
Each is reported in frames/s (best of ``--repeat`` passes, to damp other load on the
machine) and as a ratio to (1).  Target (issue): >= 120 frames/s detection at 640x480 on one
core.  The position/heading errors of (1) and (4) on the same frames are printed too, so
the speed is compared at known accuracy.

Usage: python tools/bench_tracking.py [--frames 60] [--repeat 5] [--noise 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

import cv2
import numpy as np

from snake.hw.tracking.calibration import CameraCalibration
from snake.hw.tracking.detector import MarkerDetector
from snake.hw.tracking.filters import wrap_angle
from snake.hw.tracking.homography import estimate_floor_pose
from snake.hw.tracking.layout import MarkerLayout, default_floor_markers
from snake.hw.tracking.synthetic import (
    Degradation,
    PinholeCamera,
    SceneRenderer,
    SnakeScene,
    snake_chain_pose,
)
from snake.hw.tracking.tracker import Tracker


def make_frames(renderer: SceneRenderer, n: int, noise: float) -> tuple[list, list]:
    """A robot gliding at 0.12 m/s with a travelling bending wave, sampled at 120 Hz."""
    frames, scenes = [], []
    for k in range(n):
        t = k / 120
        angles = 0.5 * np.sin(2 * np.pi * 0.8 * t - 1.2 * np.arange(4))
        xy, yaw = snake_chain_pose((-0.1 + 0.12 * t, 0.05), 0.2 * np.sin(2 * np.pi * 0.8 * t),
                                   angles)
        scene = SnakeScene(xy, yaw, np.array([0.45, -0.3]))
        scenes.append(scene)
        frames.append(renderer.render_scene(scene, Degradation(noise_sigma=noise,
                                                               blur_sigma=0.7)))
    return frames, scenes


def best_rate(fn, frames, repeat: int) -> float:
    """Frames per second of ``fn(frame, index)``, best of ``repeat`` passes."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for i, f in enumerate(frames):
            fn(f, i)
        best = min(best, time.perf_counter() - t0)
    return len(frames) / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--noise", type=float, default=3.0, help="sensor noise std, grey levels")
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()
    cv2.setNumThreads(1)

    layout = MarkerLayout(floor_markers=default_floor_markers(0.6, 0.42, 0.08))
    cam = PinholeCamera.overhead()
    renderer = SceneRenderer(cam, layout, seed=1)
    frames, scenes = make_frames(renderer, args.frames, args.noise)
    calib = CameraCalibration(cam.camera_matrix, cam.dist_coeffs, cam.image_size)

    plain = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), cv2.aruco.DetectorParameters()
    )
    tuned = MarkerDetector(layout.dictionary, edge_refine=False)
    refined = MarkerDetector(layout.dictionary, edge_refine=True)
    det0 = refined.detect(frames[0])
    projector = estimate_floor_pose(det0.corners, det0.ids, layout, calib)

    def run_plain(f, i):
        plain.detectMarkers(f)

    def run_tuned(f, i):
        tuned.detect(f)

    def run_refined(f, i):
        refined.detect(f)

    trackers = []

    def run_pipeline(f, i):
        if i == 0:
            trackers.append(Tracker(projector, layout, detector=refined))
        tr = trackers[-1]
        tr.c1_observation(tr.process(f, i / 120).state)

    rates = {
        "plain_aruco_default": best_rate(run_plain, frames, args.repeat),
        "detector_tuned": best_rate(run_tuned, frames, args.repeat),
        "detector_edge_refined": best_rate(run_refined, frames, args.repeat),
        "full_pipeline": best_rate(run_pipeline, frames, args.repeat),
    }

    # accuracy on the same frames: plain cv2.aruco corners vs the pipeline's
    def errors(detect) -> tuple[float, float, float]:
        tr = Tracker(projector, layout)
        pe, he = [], []
        for f, s in zip(frames, scenes, strict=True):
            xy, h = tr.measure(detect(f))
            ok = np.isfinite(xy[:5, 0])
            pe += list(np.linalg.norm(xy[:5][ok] - s.body_xy[ok], axis=1))
            he += list(np.abs(wrap_angle(h[:5][ok] - s.body_yaw[ok])))
        return (float(np.sqrt(np.mean(np.square(pe)))) * 1e3, float(np.max(pe)) * 1e3,
                float(np.rad2deg(np.sqrt(np.mean(np.square(he))))))

    plain_md = MarkerDetector(layout.dictionary, cv2.aruco.DetectorParameters(), False)
    acc = {"plain_aruco_default": errors(plain_md.detect), "pipeline": errors(refined.detect)}

    base = rates["plain_aruco_default"]
    print(f"{args.frames} frames 640x480, noise {args.noise}, 1 thread, best of {args.repeat}")
    for k, v in rates.items():
        print(f"  {k:24s} {v:8.1f} frames/s   {v / base:5.2f}x baseline")
    for k, (rms, mx, hd) in acc.items():
        print(f"  accuracy {k:20s} body position rms {rms:.3f} mm, max {mx:.3f} mm; "
              f"heading rms {hd:.3f} deg")
    target = 120.0
    print(f"  target >= {target:.0f} frames/s detection: "
          f"{'met' if rates['detector_edge_refined'] >= target else 'NOT met'}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rates_fps": rates, "accuracy_mm_mm_deg": acc, "frames": args.frames,
                       "noise": args.noise}, fh, indent=2)


if __name__ == "__main__":
    main()
