"""The step bench's anchors (`cargo bench -p pushoff-sim --bench step` runs this in the venv
target/bench-python, which it makes itself with the pinned packages below).

    python anchors.py DIR PASSES

DIR holds the shipped pushbot.urdf and ballbot.urdf (the bench writes them). Prints one JSON
object with the best of PASSES passes, microseconds per step at 1 kHz:

- mujoco_pushbot_us: MuJoCo's bare step (mj_step in C, nstep at a time, no Python between steps)
  of the PushBot's URDF as MuJoCo imports it (the planar base's joints and both 2-DoF arms,
  nq = 7), from rest.
- pybullet_ballbot_us: PyBullet's physics alone (stepSimulation, no control) of the Ballbot's URDF
  on a plane: a free ball, the spherical drive, both 7-DoF arms and the knob slides (17 joints),
  standing from 0.2 m up for the steps timed.
"""
import json
import sys
import time

import mujoco
import pybullet

MUJOCO_STEPS = 20000
PYBULLET_STEPS = 3000


def mujoco_step_us(urdf, passes):
    model = mujoco.MjModel.from_xml_path(urdf)
    model.opt.timestep = 0.001
    data = mujoco.MjData(model)
    best = float("inf")
    for _ in range(passes):
        mujoco.mj_resetData(model, data)
        t = time.perf_counter()
        mujoco.mj_step(model, data, nstep=MUJOCO_STEPS)
        best = min(best, (time.perf_counter() - t) / MUJOCO_STEPS)
    return 1e6 * best, {"nq": model.nq, "nv": model.nv}


def pybullet_step_us(urdf, passes):
    client = pybullet.connect(pybullet.DIRECT)
    best = float("inf")
    for _ in range(passes):
        pybullet.resetSimulation(physicsClientId=client)
        pybullet.setTimeStep(0.001, physicsClientId=client)
        pybullet.setGravity(0, 0, -9.81, physicsClientId=client)
        plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=client)
        pybullet.createMultiBody(0, plane, physicsClientId=client)
        robot = pybullet.loadURDF(urdf, [0, 0, 0.2], useFixedBase=False, physicsClientId=client)
        joints = pybullet.getNumJoints(robot, physicsClientId=client)
        t = time.perf_counter()
        for _ in range(PYBULLET_STEPS):
            pybullet.stepSimulation(physicsClientId=client)
        best = min(best, (time.perf_counter() - t) / PYBULLET_STEPS)
    pybullet.disconnect(client)
    return 1e6 * best, {"joints": joints}


def main():
    folder, passes = sys.argv[1], int(sys.argv[2])
    mj_us, mj_model = mujoco_step_us(f"{folder}/pushbot.urdf", passes)
    pb_us, pb_model = pybullet_step_us(f"{folder}/ballbot.urdf", passes)
    print(json.dumps({
        "mujoco": mujoco.__version__,
        "mujoco_pushbot_us": mj_us,
        "mujoco_pushbot_model": mj_model,
        "pybullet": pybullet.getAPIVersion(),
        "pybullet_ballbot_us": pb_us,
        "pybullet_ballbot_model": pb_model,
    }))


if __name__ == "__main__":
    main()
