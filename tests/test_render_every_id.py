"""Every registered id, both transition orders and every multi-terrain course render the lizard.

The frame is the env's ``render()`` (rgb_array, the "side" camera) after a reset and a few random
steps. Which pixels show the lizard comes from MuJoCo's segmentation rendering with the same model
and camera (a pixel is the lizard's when its geom belongs to a body other than the world, which
holds the terrain); its depth rendering gives their distance from the camera in metres. The seed is
drawn per run (set ``TERRAINRUN_RENDER_SEED`` to repeat one) and named in every failure message,
so the checks hold for seeds this file does not name. Cases are built from the registry and the
env's course list, so a new id or course is covered without editing this file. The segmentation
renderer is made and closed between the env's frames, so the env's own renderer must make its
OpenGL context current for each frame (as it must with two rendering envs in one process).
"""
import os
import secrets

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from env_ids import TESTED_IDS

import terrainrun  # noqa: F401  (registers the ids)
from terrainrun.envs.lizard import COURSES
from terrainrun.envs.registration import TASK_KWARGS
from terrainrun.model.builder import (
    CLIP_FAR_M,
    CLIP_NEAR_M,
    SIDE_CAMERA_POS_M,
    TERRAINS,
    TRANSITION_ORDERS,
    VIEW_EXTENT_M,
    build_lizard,
)
from terrainrun.model.morphology import Morphology

SEED = int(os.environ.get("TERRAINRUN_RENDER_SEED", secrets.randbelow(2**31)))
WIDTH, HEIGHT = 160, 120          # pixels (the env's default is 480 x 360; the lizard fills the same fraction)
STEPS = 10                        # control steps (50 ms) after the reset
MIN_LIZARD_FRACTION = 0.004       # of the frame; the standing lizard covers about 1.3 %
MAX_BLACK_FRACTION = 0.5          # of the frame; the black sky above the horizon is 30-37 %
BLACK_LEVEL = 10                  # a pixel is black when every channel is below this (of 255)
MULTI = "terrainrun/LizardMultiTerrain-v5"
TRANSITION = "terrainrun/LizardTransition-v5"

CASES = ([(env_id, {}) for env_id in TESTED_IDS]
         + [(TRANSITION, {"transition_order": order}) for order in TRANSITION_ORDERS
            if order != TASK_KWARGS[TRANSITION]["transition_order"]]
         + [(MULTI, {"course_weights": {course: 1.0}}) for course in COURSES])


def _case_id(case) -> str:
    env_id, kw = case
    name = env_id.split("/")[-1]
    if "transition_order" in kw:
        return f"{name}-{kw['transition_order']}"
    if "course_weights" in kw:
        return f"{name}-{next(iter(kw['course_weights']))}"
    return name


@pytest.fixture(scope="module")
def gl():
    """Skip the rendering tests where no headless OpenGL backend works (MUJOCO_GL)."""
    try:
        with mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8) as renderer:
            renderer.render()
    except Exception as err:  # no GL library on this machine
        pytest.skip(f"no headless OpenGL available (MUJOCO_GL): {err!r}")


@pytest.mark.parametrize("order", TRANSITION_ORDERS)
@pytest.mark.parametrize("terrain", TERRAINS)
def test_clip_planes_are_the_builders_metres_on_every_terrain(terrain, order):
    """MuJoCo's clip planes are fractions of model.stat.extent; the builder fixes the extent, so the
    100 m transition track leaves the near plane at CLIP_NEAR_M, well inside the camera's distance."""
    model = mujoco.MjModel.from_xml_string(build_lizard(Morphology(), terrain, transition_order=order).xml)
    assert model.stat.extent == pytest.approx(VIEW_EXTENT_M)
    assert model.vis.map.znear * model.stat.extent == pytest.approx(CLIP_NEAR_M, rel=1e-6)
    assert model.vis.map.zfar * model.stat.extent == pytest.approx(CLIP_FAR_M, rel=1e-6)
    assert model.cam("side").pos == pytest.approx(SIDE_CAMERA_POS_M)
    assert CLIP_NEAR_M < 0.1 * float(np.hypot(SIDE_CAMERA_POS_M[1], SIDE_CAMERA_POS_M[2])) < CLIP_FAR_M


def _lizard_pixels(env) -> tuple[np.ndarray, np.ndarray]:
    """Mask of the lizard's pixels in the env's camera view, and the depth image (m)."""
    sim, cam = env.unwrapped.sim, env.unwrapped.task.render.camera_name
    with mujoco.Renderer(sim.model, HEIGHT, WIDTH) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(sim.data, camera=cam)
        seg = renderer.render()
        renderer.disable_segmentation_rendering()
        renderer.enable_depth_rendering()
        renderer.update_scene(sim.data, camera=cam)
        depth = renderer.render()
    obj_id, obj_type = seg[..., 0], seg[..., 1]
    is_geom = (obj_type == mujoco.mjtObj.mjOBJ_GEOM) & (obj_id >= 0)
    body = np.full(obj_id.shape, -1)
    body[is_geom] = sim.model.geom_bodyid[obj_id[is_geom]]
    return body > 0, depth


def _check_frame(env, what: str) -> dict:
    frame = env.render()
    assert frame.shape == (HEIGHT, WIDTH, 3), what
    lizard, depth = _lizard_pixels(env)
    black = float((frame.max(axis=2) < BLACK_LEVEL).mean())
    n = int(lizard.sum())
    model = env.unwrapped.sim.model
    clip_m = (model.vis.map.znear * model.stat.extent, model.vis.map.zfar * model.stat.extent)
    msg = (f"{what}: course {env.unwrapped.course!r}, {n} lizard pixels of {lizard.size}, black fraction"
           f" {black:.3f}, clip planes {clip_m[0]:.3g}-{clip_m[1]:.3g} m")
    assert n >= MIN_LIZARD_FRACTION * lizard.size, msg
    assert black <= MAX_BLACK_FRACTION, msg
    # the rgb frame shows the lizard where the segmentation does: lit, not black
    assert frame[lizard].max(axis=1).mean() > 4 * BLACK_LEVEL, msg
    # trackcom keeps it near the middle, at about the camera's distance (0.35 m side, 0.06 m up)
    cols = np.nonzero(lizard.any(axis=0))[0]
    assert WIDTH / 4 < 0.5 * (cols[0] + cols[-1]) < 3 * WIDTH / 4, msg
    camera_m = float(np.hypot(SIDE_CAMERA_POS_M[1], SIDE_CAMERA_POS_M[2]))
    assert 0.5 * camera_m < float(np.median(depth[lizard])) < 2.0 * camera_m, msg
    return {"lizard_pixels": n, "black": black}


def _run(env, seed: int, what: str) -> None:
    env.reset(seed=seed)
    _check_frame(env, f"{what} after reset")
    env.action_space.seed(seed)
    for _ in range(STEPS):
        env.step(env.action_space.sample())
    _check_frame(env, f"{what} after {STEPS} steps")


@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_every_id_and_course_renders_the_lizard(case, gl):
    env_id, kw = case
    env = gym.make(env_id, render_mode="rgb_array", width=WIDTH, height=HEIGHT, **kw)
    try:
        _run(env, SEED, f"{_case_id(case)} (seed {SEED}; TERRAINRUN_RENDER_SEED={SEED} repeats it)")
    finally:
        env.close()


def test_multi_terrain_renders_the_lizard_on_each_episodes_course(gl):
    """Courses drawn per episode rebuild the model; the renderer made for the last one must not be
    reused, and each course's frame shows the lizard."""
    env = gym.make(MULTI, render_mode="rgb_array", width=WIDTH, height=HEIGHT)
    try:
        for k in range(4):
            env.reset(seed=SEED + k)
            _check_frame(env, f"{MULTI} episode {k} (seed {SEED + k}; TERRAINRUN_RENDER_SEED={SEED} repeats it)")
    finally:
        env.close()
