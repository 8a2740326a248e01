"""MuJoCo's RK4 step on one of the project's URDFs, for the README's
"Speed" comparison (issue 9): the cost of one `mj_step` with the RK4
integrator at 1 ms (and, for scale, its Euler step), against tsm-testbed's `plant step (Analytic, 1 substep)`
(one RK4 step of 1 ms of eq. 1), measured back to back on this machine.

    python3 -m venv /tmp/mj && /tmp/mj/bin/pip install mujoco
    /tmp/mj/bin/python docs/mujoco/rk4_step.py robots/scara.urdf

MuJoCo is not a dependency of the project: this script only measures the
reference figure. It loads the URDF as MuJoCo's compiler reads it, turns off
contacts and joint limits (the analytic plant has neither) and the other
collision work, sets RK4 at dt = 1 ms, and times `mj_step` over 200,000
steps inside MuJoCo (`nstep`, so no Python call per step), 7 samples, the
median quoted. Then, unless --no-bench, it runs the project's own bench case
(`cargo bench --bench step -- "Analytic, 1"`) and prints the ratio.
"""

import argparse
import os
import re
import statistics
import subprocess
import sys
import time

import mujoco
import numpy as np


def mujoco_step_seconds(urdf: str, integrator, steps: int, samples: int) -> float:
    model = mujoco.MjModel.from_xml_path(urdf)
    model.opt.timestep = 1e-3
    model.opt.integrator = integrator
    model.opt.disableflags |= (
        mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
    )
    data = mujoco.MjData(model)
    # The same kind of motion as the bench: a small constant torque from the
    # bench's start, reset between samples so the state stays bounded.
    ctrl = np.full(model.nv, 0.01)
    times = []
    for _ in range(samples):
        mujoco.mj_resetData(model, data)
        data.qfrc_applied[:] = ctrl
        mujoco.mj_step(model, data, nstep=1000)  # warm-up
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        times.append((time.perf_counter() - start) / steps)
    return statistics.median(times), model


def machine() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            info = f.read()
        name = re.search(r"model name\s*:\s*(.*)", info).group(1)
        cores = info.count("processor\t:")
        load = open("/proc/loadavg").read().split()[:3]
        return f"{name}, {cores} logical cores, load average {' '.join(load)}"
    except OSError:
        return "unknown machine"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("urdf", help="URDF file, e.g. robots/scara.urdf")
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--samples", type=int, default=7)
    ap.add_argument("--no-bench", action="store_true", help="skip the project's bench")
    args = ap.parse_args()
    if not os.path.isfile(args.urdf):
        print(f"{args.urdf}: no such file (give a URDF path, e.g. robots/scara.urdf)", file=sys.stderr)
        return 2
    print(f"machine: {machine()}")
    mj, model = mujoco_step_seconds(args.urdf, mujoco.mjtIntegrator.mjINT_RK4, args.steps, args.samples)
    print(f"MuJoCo {mujoco.__version__} RK4 mj_step, 1 ms, nv = {model.nv}: {mj * 1e6:.3f} µs (median of {args.samples})")
    euler, _ = mujoco_step_seconds(args.urdf, mujoco.mjtIntegrator.mjINT_EULER, args.steps, args.samples)
    print(f"MuJoCo {mujoco.__version__} Euler mj_step, 1 ms (for scale): {euler * 1e6:.3f} µs")
    if args.no_bench:
        return 0
    out = subprocess.run(
        ["cargo", "bench", "--bench", "step", "--", "Analytic, 1"],
        capture_output=True, text=True, check=True,
    ).stdout
    line = next(l for l in out.splitlines() if l.startswith("plant step (Analytic, 1 substep)"))
    value, unit = re.search(r"([0-9.]+) (µs|ms)", line).groups()
    ours = float(value) * (1e-6 if unit == "µs" else 1e-3)
    print(line)
    print(f"plant step (Analytic, 1 substep) / MuJoCo RK4 mj_step: {ours / mj:.3f}   (target ≤ 0.7)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
