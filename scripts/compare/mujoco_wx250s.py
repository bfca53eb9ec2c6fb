#!/usr/bin/env python3
"""MuJoCo beside sinkbench on the same machine: the cases of sinkbench's own benches.

Physics, as `cargo bench -p sinkbench-sim --bench control_step` measures it:
  resting  the WidowX (MuJoCo Menagerie's trossen_wx250s) and 10 free objects (5 boxes,
           5 cylinders, 3-6 cm) resting on the floor in a ring 0.30 m around its base;
           one 5 Hz control step = 0.2 s of simulated time at the model's 2 ms timestep,
           the position actuators following smooth joint targets;
  sweep    the same, with the gripper lowered to about 2 cm over the floor and the waist
           swept through the ring (contact-rich pushing), per control step.
Rendering, as `cargo bench -p sinkbench-sim --bench render` measures it:
  256x256 RGB + depth offscreen, "lean" (no shadows, no reflections, no multisampling), the
  like-for-like case for sinkbench's frame without shadows; and MuJoCo's default quality.

Every figure is the median of --repeats runs (min and max beside it); each physics run starts
from the same saved state, so the runs do the same work.

Setup (from the repository root):
    python3 -m venv .venv-mujoco
    .venv-mujoco/bin/pip install mujoco==4.0.1
    apt-get install -y libegl1 libegl-mesa0        # rendering on Mesa's llvmpipe (EGL)
Run:
    MUJOCO_GL=egl .venv-mujoco/bin/python scripts/compare/mujoco_wx250s.py [--repeats 7] [--skip-render]
The model is assets/menagerie_wx250s/ (BSD-3, see its README).
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402  (MUJOCO_GL must be set first)
import numpy as np  # noqa: E402

MODEL = pathlib.Path(__file__).resolve().parents[2] / "assets/menagerie_wx250s/scene.xml"
CONTROL_DT = 0.2


def scene_with_objects() -> mujoco.MjModel:
    """The Menagerie scene plus 10 free objects on a ring around the base."""
    spec = mujoco.MjSpec.from_file(str(MODEL))
    rng = np.random.default_rng(0)
    for k in range(10):
        a = 2 * math.pi * k / 10
        body = spec.worldbody.add_body(name=f"obj{k}", pos=[0.30 * math.cos(a), 0.30 * math.sin(a), 0.05])
        body.add_freejoint()
        size = rng.uniform(0.015, 0.03)
        if k % 2 == 0:
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[size, size, size], mass=0.05)
        else:
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[size, size * 1.5, 0], mass=0.05)
    return spec.compile()


def settle(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.ctrl[:] = m.key_ctrl[0]
    for _ in range(int(2.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)


def control_steps(m, d, start, sweep: bool, n: int) -> float:
    """Seconds per 5 Hz control step over n steps from `start`."""
    mujoco.mj_setState(m, d, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    home = m.key_ctrl[0].copy()
    substeps = int(round(CONTROL_DT / m.opt.timestep))
    t0 = time.perf_counter()
    for i in range(n):
        target = home.copy()
        if sweep:
            # Shoulder and elbow bring the gripper down near the floor; the waist sweeps.
            target[0] = -1.2 + 2.4 * i / max(n - 1, 1)
            target[1], target[2], target[4] = 0.55, 0.25, 0.75
        else:
            target[:5] += 0.2 * np.sin(0.5 * i + np.arange(5))
        d.ctrl[:] = target
        for _ in range(substeps):
            mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / n


def stats(xs):
    return statistics.median(xs), min(xs), max(xs)


def physics(repeats: int) -> None:
    m = scene_with_objects()
    d = mujoco.MjData(m)
    settle(m, d)
    start = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(m, d, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    for name, sweep, n in [("resting", False, 25), ("sweep", True, 36)]:
        med, lo, hi = stats([control_steps(m, d, start, sweep, n) for _ in range(repeats)])
        print(f"physics {name:8s} ms per 5 Hz step: {med * 1e3:7.2f} (min {lo * 1e3:.2f}, max {hi * 1e3:.2f})")


def render(repeats: int) -> None:
    m = scene_with_objects()
    d = mujoco.MjData(m)
    settle(m, d)
    for quality in ["default", "lean"]:
        if quality == "lean":
            m.vis.quality.shadowsize = 0
            m.vis.quality.offsamples = 0
            m.mat_reflectance[:] = 0
        r = mujoco.Renderer(m, 256, 256)
        r.update_scene(d)
        r.render()  # warm-up: the first frame compiles shaders and uploads meshes
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(20):
                r.update_scene(d)
                r.render()
                r.enable_depth_rendering()
                r.render()
                r.disable_depth_rendering()
            times.append((time.perf_counter() - t0) / 20)
        med, lo, hi = stats(times)
        print(f"render 256x256 rgb+depth {quality:8s} ms per frame: {med * 1e3:7.2f} (min {lo * 1e3:.2f}, max {hi * 1e3:.2f})")
        r.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--skip-render", action="store_true")
    ap.add_argument("--skip-physics", action="store_true")
    a = ap.parse_args()
    print(f"MuJoCo {mujoco.__version__}, MUJOCO_GL={os.environ['MUJOCO_GL']}")
    if not a.skip_physics:
        physics(a.repeats)
    if not a.skip_render:
        render(a.repeats)


if __name__ == "__main__":
    main()
