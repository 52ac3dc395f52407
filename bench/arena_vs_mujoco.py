#!/usr/bin/env python3
"""Benchmark: Striker's arena engines against Python MuJoCo on two-G1 scenes.

In one run, for each robot count N, it times:
1. `striker sim bench --robots N --json`: the arena on rapier;
2. `striker --engine mujoco sim bench --robots N --json`: the arena on the
   Rust MuJoCo backend (skipped, with a note, if the binary was built
   without `--features mujoco`);
3. Python MuJoCo stepping the very scene the Rust backend compiles
   (`striker sim mjcf --robots N`: our G1 model, our colliders, the spawn
   keyframe and the standing controller's gains): the like-for-like peer;
4. Python MuJoCo on the public G1 MJCF (`g1.xml`, its own collision
   geometry: fewer foot contacts), built as described below.
It prints physics and control steps per second for each and the ratios
against the peers (control steps/s). This is a benchmark, not a test: it
asserts no speed, it only checks that the robots are still standing
(pelvis z > 0.6 m) so the figures are for a sane simulation, and exits 1 if
they are not. Install `mujoco==3.17.0` (the library the Rust backend links)
for a same-library comparison; the version used is printed.

The g1.xml MuJoCo scene is built with `mujoco.MjSpec` from the G1 MJCF read at run
time (never copied into the repo): the file is loaded once per robot and
attached with prefixes `red_` / `blue_` to frames at x = -0.5 m (yaw 0) and
x = +0.5 m (yaw pi), so the robots face each other 1.0 m apart.

Fairness choices (kept identical to the arena where the arena defines them):
- Physics dt 5 ms, integrator implicitfast, 4 physics steps per 50 Hz control
  step; the controller holds the `home` keyframe as PD targets.
- Actuators: one MuJoCo `position` actuator per joint (an implicit PD, like
  rapier's force-based joint motor) with kp = I*w^2, kv = 2*I*zeta*w,
  w = 2*pi*10*stiff_factor, zeta = 2, I = the joint's armature, and the force
  clamped to +-torque limit (forcelimited). `--stiff-factor 3` (default) is
  the arena's high-stiffness standing controller: kp x9, kd x3.
- Armature from the G1 reference table; joint damping 0; visual mesh geoms
  and the IMU sensors are removed (the arena computes neither).
- Ground: plane, friction 0.6, condim 3 (Coulomb friction only, as rapier),
  priority 2 so its friction and condim override the robot geoms'
  (priority 1, condim 6 in the MJCF). `--ground-condim 6` restores the
  torsional/rolling friction.
- Solver: MuJoCo defaults unless flags say otherwise: Newton, 100 iterations,
  50 line-search iterations, tolerance 1e-8 (it exits early, usually after a
  few iterations; the mean per step is reported). `--mj-solver pgs
  --mj-iterations 4` approximates rapier's 1 substep x 4 PGS iterations.
  Pyramidal cones, islands on (MuJoCo's defaults), sleeping off.
- Single-threaded: OMP/MKL/OpenBLAS/rayon thread counts are set to 1 before
  numpy/mujoco load, and passed to the striker process; `--cpu K` pins both
  to one core. MuJoCo steps a model on one thread anyway.
- Timing: time.perf_counter (wall) around S simulated seconds after a
  warm-up, median over `--repeats`; thread CPU time is reported alongside.
  `--rounds` runs all cases that many times, interleaved, and each ratio is
  taken within a round (paired) and reported as the median over rounds, so
  a slow spell of a shared machine does not favour one side.
  The Python loop overhead (one mj_step(nstep=4) call per control step) is
  included, as the arena's controller loop is on its side.
"""

from __future__ import annotations

import os

# Must precede the numpy / mujoco imports to take effect.
THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "RAYON_NUM_THREADS": "1",
}
os.environ.update(THREAD_ENV)

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_XML = REPO_ROOT / ".." / "shared" / "reference" / "unitree_g1" / "g1.xml"
DEFAULT_STRIKER = REPO_ROOT / "target" / "release" / "striker"

PHYSICS_DT = 0.005
PHYSICS_STEPS_PER_CONTROL = 4
NATURAL_FREQ_HZ = 10.0
DAMPING_RATIO = 2.0
STANDING_Z = 0.6
GROUND_FRICTION = 0.6
HOME_PELVIS_Z = 0.80

# (armature kg*m^2, torque limit N*m) per joint class, from the G1 reference.
JOINT_CLASS = {
    "hip_pitch": (0.01017752, 88.0),
    "hip_yaw": (0.01017752, 88.0),
    "waist_yaw": (0.01017752, 88.0),
    "hip_roll": (0.025101925, 139.0),
    "knee": (0.025101925, 139.0),
    "ankle_pitch": (0.00721945, 50.0),
    "ankle_roll": (0.00721945, 50.0),
    "waist_roll": (0.00721945, 50.0),
    "waist_pitch": (0.00721945, 50.0),
    "shoulder_pitch": (0.003609725, 25.0),
    "shoulder_roll": (0.003609725, 25.0),
    "shoulder_yaw": (0.003609725, 25.0),
    "elbow": (0.003609725, 25.0),
    "wrist_roll": (0.003609725, 25.0),
    "wrist_pitch": (0.00425, 5.0),
    "wrist_yaw": (0.00425, 5.0),
}

# `home` keyframe (radians); unlisted joints 0.
HOME_POSE = {
    "left_hip_pitch_joint": -0.1,
    "right_hip_pitch_joint": -0.1,
    "left_knee_joint": 0.3,
    "right_knee_joint": 0.3,
    "left_ankle_pitch_joint": -0.2,
    "right_ankle_pitch_joint": -0.2,
    "left_shoulder_pitch_joint": 0.35,
    "right_shoulder_pitch_joint": 0.35,
    "left_shoulder_roll_joint": 0.18,
    "right_shoulder_roll_joint": -0.18,
    "left_elbow_joint": 0.87,
    "right_elbow_joint": 0.87,
}

# prefix, x position (m), yaw (rad)
PLACEMENTS = [("red_", -0.5, 0.0), ("blue_", 0.5, math.pi)]

SOLVERS = {
    "newton": mujoco.mjtSolver.mjSOL_NEWTON,
    "pgs": mujoco.mjtSolver.mjSOL_PGS,
    "cg": mujoco.mjtSolver.mjSOL_CG,
}


def joint_class(joint_name: str) -> tuple[float, float]:
    """(armature, torque limit) of a G1 hinge such as `left_knee_joint`."""
    key = joint_name.removesuffix("_joint")
    for side in ("left_", "right_"):
        key = key.removeprefix(side)
    if key not in JOINT_CLASS:
        raise KeyError(f"joint `{joint_name}`: no armature/limit class `{key}`")
    return JOINT_CLASS[key]


def pd_gains(armature: float, stiff_factor: float) -> tuple[float, float]:
    """kp = I*w^2, kd = 2*I*zeta*w with w = 2*pi*10 Hz * stiff_factor."""
    omega = 2.0 * math.pi * NATURAL_FREQ_HZ * stiff_factor
    return armature * omega**2, 2.0 * armature * DAMPING_RATIO * omega


def load_robot(xml_path: Path, stiff_factor: float) -> mujoco.MjSpec:
    """One G1 spec: meshes and sensors stripped, armature and PD actuators set."""
    spec = mujoco.MjSpec.from_file(str(xml_path))
    for geom in [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH]:
        spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    for sensor in list(spec.sensors):
        spec.delete(sensor)
    for joint in spec.joints:
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        armature, limit = joint_class(joint.name)
        joint.armature = armature
        joint.damping = np.zeros_like(joint.damping)
        kp, kd = pd_gains(armature, stiff_factor)
        act = spec.add_actuator(name=joint.name, target=joint.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=kp, kv=kd)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-limit, limit]
    return spec


def build_scene(xml_path: Path, robots: int, args: argparse.Namespace) -> mujoco.MjModel:
    """Arena: ground plane, light, `robots` G1s facing each other 1.0 m apart."""
    scene = mujoco.MjSpec()
    scene.modelname = f"arena_{robots}x_g1"
    opt = scene.option
    opt.timestep = PHYSICS_DT
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = SOLVERS[args.mj_solver]
    if args.mj_iterations is not None:
        opt.iterations = args.mj_iterations
    if args.mj_ls_iterations is not None:
        opt.ls_iterations = args.mj_ls_iterations
    scene.worldbody.add_geom(
        name="ground",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        friction=[GROUND_FRICTION, 0.005, 0.0001],
        condim=args.ground_condim,
        priority=2,
    )
    scene.worldbody.add_light(pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0])
    for prefix, x, yaw in PLACEMENTS[:robots]:
        frame = scene.worldbody.add_frame(
            pos=[x, 0.0, 0.0], quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        )
        scene.attach(load_robot(xml_path, args.stiff_factor), prefix=prefix, frame=frame)
    return scene.compile()


def home_state(model: mujoco.MjModel, robots: int) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, ctrl) of every robot in the home keyframe, pelvis at z 0.80."""
    qpos = model.qpos0.copy()
    for prefix, _, _ in PLACEMENTS[:robots]:
        base = model.joint(f"{prefix}floating_base_joint")
        qpos[base.qposadr[0] + 2] = HOME_PELVIS_Z
        for name, angle in HOME_POSE.items():
            qpos[model.joint(prefix + name).qposadr[0]] = angle
    ctrl = np.array([qpos[model.jnt_qposadr[j]] for j in model.actuator_trnid[:, 0]])
    return qpos, ctrl


def reset(model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray) -> None:
    mujoco.mj_resetData(model, data)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)


def simulate(model, data, ctrl, control_steps: int) -> tuple[float, float, float]:
    """Runs the control loop; returns (wall s, thread CPU s, mean solver iters)."""
    niter = 0
    wall0, cpu0 = time.perf_counter(), time.thread_time()
    for _ in range(control_steps):
        data.ctrl[:] = ctrl  # standing controller: hold the home targets
        mujoco.mj_step(model, data, nstep=PHYSICS_STEPS_PER_CONTROL)
        niter += int(data.solver_niter[: max(data.nisland, 1)].max())
    wall, cpu = time.perf_counter() - wall0, time.thread_time() - cpu0
    return wall, cpu, niter / max(control_steps, 1)


def run_mujoco(xml_path: Path, robots: int, args: argparse.Namespace) -> dict:
    """MuJoCo on the public G1 MJCF for `robots` G1s."""
    model = build_scene(xml_path, robots, args)
    qpos, ctrl = home_state(model, robots)
    pelvises = {prefix.rstrip("_"): f"{prefix}pelvis" for prefix, _, _ in PLACEMENTS[:robots]}
    result = time_model(model, qpos, ctrl, pelvises, args)
    result["engine"] = f"python mujoco {mujoco.__version__} (g1.xml)"
    result["solver"] = args.mj_solver
    return result


def run_mujoco_striker_scene(striker: Path, robots: int, args: argparse.Namespace) -> dict:
    """MuJoCo on the scene the Rust backend compiles (`striker sim mjcf`)."""
    sets = [a for kv in args.striker_set for a in ("--set", kv)]
    cmd = [str(striker), *sets, "sim", "mjcf", "--robots", str(robots)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    if proc.returncode != 0:
        sys.exit(f"error: `{' '.join(cmd)}` exited {proc.returncode}:\n{proc.stderr[-2000:]}")
    model = mujoco.MjModel.from_xml_string(proc.stdout)
    key = model.key("spawn")
    pelvises = {f"r{r}": f"r{r}/pelvis" for r in range(robots)}
    result = time_model(model, key.qpos.copy(), key.ctrl.copy(), pelvises, args)
    result["engine"] = f"python mujoco {mujoco.__version__} (striker scene)"
    result["solver"] = mujoco.mjtSolver(model.opt.solver).name.removeprefix("mjSOL_").lower()
    return result


def time_model(model, qpos, ctrl, pelvises: dict, args: argparse.Namespace) -> dict:
    """Times `args.seconds` of the control loop holding `ctrl`, from `qpos`."""
    data = mujoco.MjData(model)
    control_dt = PHYSICS_DT * PHYSICS_STEPS_PER_CONTROL
    control_steps = round(args.seconds / control_dt)

    reset(model, data, qpos)
    simulate(model, data, ctrl, round(args.warmup / control_dt))

    walls, cpus, iters, heights, finite = [], [], [], [], True
    for _ in range(args.repeats):
        reset(model, data, qpos)
        wall, cpu, it = simulate(model, data, ctrl, control_steps)
        walls.append(wall)
        cpus.append(cpu)
        iters.append(it)
        heights.append({k: float(data.xpos[model.body(b).id][2]) for k, b in pelvises.items()})
        finite &= bool(np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all())
    wall = statistics.median(walls)
    physics_steps = control_steps * PHYSICS_STEPS_PER_CONTROL
    standing = finite and all(z > STANDING_Z for h in heights for z in h.values())
    return {
        "robots": len(pelvises),
        "seconds": args.seconds,
        "physics_dt": PHYSICS_DT,
        "control_dt": control_dt,
        "physics_steps": physics_steps,
        "control_steps": control_steps,
        "wall_s": wall,
        "wall_s_all": walls,
        "thread_cpu_s": statistics.median(cpus),
        "physics_steps_per_s": physics_steps / wall,
        "control_steps_per_s": control_steps / wall,
        "us_per_physics_step": 1e6 * wall / physics_steps,
        "mass_kg_per_robot": float(model.body_subtreemass[0]) / len(pelvises),
        "nv": int(model.nv),
        "nu": int(model.nu),
        "ngeom": int(model.ngeom),
        "iterations": int(model.opt.iterations),
        "ls_iterations": int(model.opt.ls_iterations),
        "mean_solver_iterations": statistics.mean(iters),
        "contacts_at_end": int(data.ncon),
        "pelvis_z_end": heights[-1],
        "standing": standing,
    }


def run_striker(striker: Path, engine: str, robots: int,
                args: argparse.Namespace) -> dict | None:
    """Runs `striker --engine E sim bench ... --json` `repeats` times; median
    by wall_s. None if this binary has no such engine."""
    sets = [a for kv in args.striker_set for a in ("--set", kv)]
    cmd = [str(striker), "--engine", engine, *sets, "sim", "bench", "--robots", str(robots),
           "--seconds", str(args.seconds), "--json"]
    env = {**os.environ, **THREAD_ENV}
    runs = []
    for _ in range(args.repeats):
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env,
                              timeout=args.striker_timeout)
        if proc.returncode != 0 and "not in this build" in proc.stderr:
            print(f"note: {striker} was built without `--features mujoco`; "
                  f"no `{engine}` figures", file=sys.stderr)
            return None
        if proc.returncode != 0:
            sys.exit(f"error: `{' '.join(cmd)}` exited {proc.returncode}:\n"
                     f"{proc.stderr[-2000:]}")
        runs.append(parse_striker_json(proc.stdout, cmd))
    runs.sort(key=lambda r: r["wall_s"])
    result = dict(runs[len(runs) // 2])
    result["engine"] = f"striker ({engine})"
    result["wall_s_all"] = [r["wall_s"] for r in runs]
    result["us_per_physics_step"] = 1e6 * result["wall_s"] / result["physics_steps"]
    if "pelvis_heights" in result:
        result["standing"] = all(z > STANDING_Z for z in result["pelvis_heights"])
    return result


def median_round(runs: list[dict]) -> dict:
    """The run with the median control steps/s, with every round's figure."""
    ranked = sorted(runs, key=lambda r: r["control_steps_per_s"])
    result = dict(ranked[len(ranked) // 2])
    result["control_steps_per_s_rounds"] = [r["control_steps_per_s"] for r in runs]
    result["standing"] = all(r.get("standing") is not False for r in runs)
    return result


def parse_striker_json(stdout: str, cmd: list[str]) -> dict:
    """The bench report: the whole stdout, or else its last `{...}` line."""
    candidates = [stdout] + [l for l in reversed(stdout.splitlines()) if l.startswith("{")]
    for text in candidates:
        try:
            report = json.loads(text)
            break
        except json.JSONDecodeError:
            continue
    else:
        sys.exit(f"error: no JSON report in the stdout of `{' '.join(cmd)}`:\n{stdout[-2000:]}")
    required = ("robots", "physics_steps", "control_steps", "wall_s",
                "physics_steps_per_s", "control_steps_per_s")
    missing = [k for k in required if k not in report]
    if missing:
        sys.exit(f"error: striker JSON report lacks {missing}: {report}")
    return report


def print_table(results: list[dict], ratios: list[dict]) -> None:
    header = ("engine", "robots", "physics steps/s", "control steps/s", "µs/physics step",
              "CPU µs/step", "standing")
    rows = []
    for r in results:
        standing = r.get("standing")
        heights = r.get("pelvis_z_end")
        stand = "n/a" if standing is None else ("yes" if standing else "NO")
        if heights:
            stand += " (" + ", ".join(f"{k} {z:.3f} m" for k, z in heights.items()) + ")"
        cpu = r.get("thread_cpu_s")
        cpu_us = "n/a" if cpu is None else f"{1e6 * cpu / r['physics_steps']:.1f}"
        rows.append((r["engine"], str(r["robots"]), f"{r['physics_steps_per_s']:,.0f}",
                     f"{r['control_steps_per_s']:,.0f}", f"{r['us_per_physics_step']:.1f}",
                     cpu_us, stand))
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(header)]
    line = "  ".join("{:<%d}" % w for w in widths)
    print(line.format(*header))  # µs/physics step is wall time; CPU is thread time
    print("  ".join("-" * w for w in widths))
    for row in rows:
        print(line.format(*row))
    for r in results:
        if r["engine"].startswith("python mujoco"):
            print(f"\nmujoco, {r['robots']} robot(s): {r['solver']} solver, iterations "
                  f"{r['iterations']}, ls_iterations {r['ls_iterations']}, mean solver "
                  f"iterations/step {r['mean_solver_iterations']:.2f}, contacts at end "
                  f"{r['contacts_at_end']}, {r['mass_kg_per_robot']:.2f} kg/robot, "
                  f"thread CPU {r['thread_cpu_s']:.3f} s of wall {r['wall_s']:.3f} s")
        elif "profile" in r:
            print(f"\nstriker profile, {r['robots']} robot(s):")
            print(json.dumps(r["profile"], indent=2))
    print()
    for q in ratios:
        spread = ", ".join(f"{x:.3f}" for x in q["ratio_rounds"])
        print(f"{q['robots']} robot(s), control steps/s, {q['ours']} / {q['peer']}: "
              f"{q['ratio']:.3f} (median of rounds: {spread})")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--xml", type=Path, default=DEFAULT_XML,
                   help="G1 MJCF, read at run time (default: %(default)s)")
    p.add_argument("--striker", type=Path, default=DEFAULT_STRIKER,
                   help="striker binary (default: %(default)s)")
    p.add_argument("--skip-striker", action="store_true", help="MuJoCo figures only")
    p.add_argument("--robots", type=int, nargs="+", choices=(1, 2), default=[2],
                   help="robot counts to run, e.g. `--robots 1 2` (default: 2)")
    p.add_argument("--seconds", type=float, default=10.0, help="simulated seconds timed (default: 10)")
    p.add_argument("--warmup", type=float, default=1.0,
                   help="simulated seconds of MuJoCo warm-up before timing (default: 1)")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per case and round, median kept (default: 3)")
    p.add_argument("--rounds", type=int, default=3,
                   help="rounds over all cases, interleaved; ratios are paired per round and "
                        "their median reported (default: 3)")
    p.add_argument("--striker-set", action="append", default=[], metavar="KEY=VALUE",
                   help="config override passed to striker as --set, e.g. "
                        "arena.rapier.merge_link_colliders=false (repeatable)")
    p.add_argument("--stiff-factor", type=float, default=3.0,
                   help="standing controller: natural frequency x this (kp x f^2, kd x f; default: 3)")
    p.add_argument("--mj-solver", choices=sorted(SOLVERS), default="newton",
                   help="MuJoCo constraint solver (default: newton)")
    p.add_argument("--mj-iterations", type=int, default=None,
                   help="MuJoCo opt.iterations (default: MuJoCo's, 100)")
    p.add_argument("--mj-ls-iterations", type=int, default=None,
                   help="MuJoCo opt.ls_iterations (default: MuJoCo's, 50)")
    p.add_argument("--ground-condim", type=int, choices=(1, 3, 4, 6), default=3,
                   help="contact dimensionality of ground contacts (default: 3, Coulomb only)")
    p.add_argument("--cpu", type=int, default=None, help="pin this process and striker to one core")
    p.add_argument("--striker-timeout", type=float, default=600.0,
                   help="seconds before a striker run is killed (default: 600)")
    p.add_argument("--json", action="store_true", help="print all figures as JSON instead of a table")
    args = p.parse_args(argv)
    if args.seconds <= 0 or args.warmup < 0 or args.repeats < 1 or args.rounds < 1:
        p.error("--seconds must be > 0, --warmup >= 0, --repeats >= 1, --rounds >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})  # inherited by the striker process
    xml_path = args.xml.resolve()
    if not xml_path.is_file():
        sys.exit(f"error: G1 MJCF not found at {xml_path} (pass --xml PATH)")

    if not args.skip_striker and not args.striker.is_file():
        sys.exit(
            f"error: striker binary not found at {args.striker}\n"
            "build it with: cargo build --release --features mujoco   (or pass "
            "--striker PATH, or --skip-striker for the g1.xml figures only)"
        )
    results, ratios = [], []
    for robots in sorted(set(args.robots)):
        # Rounds interleave the cases, so a slow spell of a shared machine
        # hits every case of a round alike; each ratio is paired per round.
        rounds = []
        for _ in range(args.rounds):
            case = {"g1xml": run_mujoco(xml_path, robots, args)}
            if not args.skip_striker:
                case["rapier"] = run_striker(args.striker, "rapier", robots, args)
                case["ours_mj"] = run_striker(args.striker, "mujoco", robots, args)
                case["same"] = run_mujoco_striker_scene(args.striker, robots, args)
            rounds.append(case)
        order = ("rapier", "ours_mj", "same", "g1xml")
        for name in order:
            if rounds[0].get(name) is not None:
                results.append(median_round([c[name] for c in rounds]))
        for ours, peer in (("rapier", "same"), ("rapier", "g1xml"), ("ours_mj", "same")):
            if rounds[0].get(ours) is None or rounds[0].get(peer) is None:
                continue
            paired = [c[ours]["control_steps_per_s"] / c[peer]["control_steps_per_s"]
                      for c in rounds]
            ratios.append({"robots": robots, "ours": rounds[0][ours]["engine"],
                           "peer": rounds[0][peer]["engine"],
                           "ratio": statistics.median(paired), "ratio_rounds": paired})

    if args.json:
        config = {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}
        print(json.dumps({"config": config, "threads_env": THREAD_ENV,
                          "results": results, "ratios": ratios}, indent=2))
    else:
        print_table(results, ratios)
    fallen = [r for r in results if r.get("standing") is False]
    if fallen:
        print(f"warning: robots fell in {[(r['engine'], r['robots']) for r in fallen]}; "
              "figures are not for a standing arena", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
