//! The runtime's safety behaviour on the simulated G1 (rapier), asserted on
//! the commands it sent and the joint torques the robot produced: the
//! soft start, the watchdog (stale readings: hold, then damping only), a
//! NaN reading, a NaN action, an out-of-range action, a late cycle, and the
//! artefact gate.

mod common;

use common::*;
use striker_deploy::DeployPolicy;
use striker_deploy::runtime::{
    GateError, Observer, OpponentPose, PoseSource, Robot, Runtime, RuntimeConfig, RuntimeReport,
    SimOpponent, SimRobot, Task,
};
use striker_sim::arena::{ArenaConfig, Gains};
use striker_sim::robot::g1;

/// The policy's actor made to output `values` (one per action), whatever
/// it observes.
fn constant_each(mut d: DeployPolicy, values: &[f32]) -> DeployPolicy {
    let last = *d.actor.layers().last().unwrap();
    let v = d.actor.params_mut().values_mut();
    let n = last.in_dim * last.out_dim;
    v[last.weight..last.weight + n].fill(0.0);
    v[last.bias..last.bias + last.out_dim].copy_from_slice(values);
    d
}

/// The same action `value` on every joint.
fn constant(d: DeployPolicy, value: f32) -> DeployPolicy {
    constant_each(d, &[value; 29])
}

/// The shoulder pitch and elbow joints of both arms (the G1's order):
/// pitch axes alike on both sides, so one offset bends both arms alike.
const ARMS: [usize; 4] = [15, 18, 22, 25];

fn sim(robots: usize) -> SimRobot {
    let cfg = ArenaConfig {
        robots,
        ..ArenaConfig::default()
    };
    SimRobot::new(&g1(), cfg, 1).unwrap()
}

fn boxer_runtime(d: DeployPolicy, robot: &SimRobot) -> Runtime {
    let task = Observer::boxer_task(robot.model()).unwrap();
    Runtime::new(d, robot, task, RuntimeConfig::default()).unwrap()
}

/// A fault injected after a given cycle (so the next ones show it).
#[derive(Clone, Copy)]
enum Fault {
    /// The next `n` readings repeat the last one.
    Stale(u32),
    /// The next reading has a NaN joint velocity.
    Nan,
    /// The next command is sent `n` control steps late.
    Late(u32),
}

/// Runs `seconds` of the runtime against the standing opponent, with
/// `faults` injected after the cycles they name.
fn run_with(
    rt: &mut Runtime,
    robot: &mut SimRobot,
    seconds: f64,
    faults: &[(u64, Fault)],
) -> RuntimeReport {
    let mut opp = robot.opponent().unwrap();
    let handle = robot.clone();
    let mut cycle = 0u64;
    let stop = |_: &dyn Robot| {
        for (at, f) in faults {
            if *at == cycle {
                let mut fs = handle.faults();
                match *f {
                    Fault::Stale(n) => fs.stale_reads = n,
                    Fault::Nan => fs.nan_read = true,
                    Fault::Late(n) => fs.late_steps = n,
                }
            }
        }
        cycle += 1;
        false
    };
    rt.run(robot, Some(&mut opp), seconds, stop).unwrap()
}

fn run(rt: &mut Runtime, robot: &mut SimRobot, seconds: f64) -> RuntimeReport {
    run_with(rt, robot, seconds, &[])
}

fn nominal() -> Gains {
    Gains::from_armature(&g1(), 10.0, 2.0, 1.0)
}
fn standing() -> Gains {
    Gains::from_armature(&g1(), 10.0, 2.0, 3.0)
}

#[test]
fn soft_start_stands_then_blends_gains_and_targets_over_two_seconds() {
    // The policy asks for the shoulders and elbows 0.3 rad off the keyframe
    // from its first cycle on.
    let (d, _) = raw_boxer(1);
    let mut action = [0.0; 29];
    for j in ARMS {
        action[j] = 1.2;
    }
    let d = constant_each(d, &action);
    let mut robot = sim(2);
    let mut rt = boxer_runtime(d, &robot);
    let report = run(&mut rt, &mut robot, 3.2);
    let cmds = robot.commands();
    let (nom, st) = (nominal(), standing());
    assert_eq!(report.cycles_by_mode["stand"], 50, "{report:?}");
    assert_eq!(report.cycles_by_mode["blend"], 100);
    assert_eq!(report.cycles_by_mode["policy"], 10);
    // Standing: the joint angles of the first reading (the spawn
    // keyframe, as the engine holds it) at the standing gains.
    let default = &d_default();
    let first = &robot.reads()[0].state.joint_pos;
    assert!(first.iter().zip(default).all(|(a, b)| (a - b).abs() < 1e-6));
    for (_, c) in &cmds[..50] {
        assert_eq!(&c.q, first);
        assert_eq!(c.kp, st.kp);
        assert_eq!(c.kd, st.kd);
    }
    // Halfway through the blend: halfway gains.
    let (_, mid) = &cmds[100];
    for j in 0..29 {
        let want = 0.5 * (st.kp[j] + nom.kp[j]);
        assert!((mid.kp[j] - want).abs() < 1e-9 * want);
    }
    // The policy's gains at the end, and its targets.
    let (_, end) = cmds.last().unwrap();
    assert_eq!(end.kp, nom.kp);
    for j in ARMS {
        assert!(
            (end.q[j] - default[j] - 0.3).abs() < 1e-6,
            "joint {j}: {}",
            end.q[j]
        );
    }
    // On the robot: no torque step. Each of these joints' largest torque change
    // from one cycle to the next, from the last standing cycles through
    // the blend to the policy's first, against the step an immediate start
    // would make (kp·0.3 rad, clamped at the joint's limit).
    let torques = robot.torques();
    let model = g1();
    let limits: Vec<f64> = model.joints().map(|j| j.torque_limit).collect();
    let worst = ARMS
        .into_iter()
        .map(|j| {
            let step = torques[45..]
                .windows(2)
                .map(|w| (w[1][j] - w[0][j]).abs())
                .fold(0.0, f64::max);
            step / (nom.kp[j] * 0.3).min(limits[j])
        })
        .fold(0.0, f64::max);
    println!(
        "soft start: largest per-cycle torque change of an arm joint: {worst:.3} of an immediate start's"
    );
    assert!(worst < 0.2, "{worst}");
    let z = robot.truth().0.root_pos.z;
    assert!(z > 0.6, "still standing: pelvis at {z} m");
}

fn d_default() -> Vec<f64> {
    striker_sim::arena::spawn_pose(&g1(), &ArenaConfig::default())
        .unwrap()
        .1
}

/// Asserts that every command from index `from` on is damping only: kp =
/// 0 and the damping gains.
fn damping_only(robot: &SimRobot, from: usize) {
    let damp: Vec<f64> = nominal().kd.iter().map(|k| 3.0 * k).collect();
    let cmds = robot.commands();
    for (_, c) in &cmds[from..] {
        assert!(c.kp.iter().all(|&k| k == 0.0), "damping only: kp = 0");
        assert_eq!(c.kd, damp);
    }
}

#[test]
fn stale_readings_hold_then_damp_and_latch() {
    let (d, _) = raw_boxer(2);
    let mut robot = sim(2);
    let mut rt = boxer_runtime(constant(d, 0.0), &robot);
    // After cycle 179 (in the policy's phase) the stream stops for 4
    // readings: ages 1..4 periods, the last two past 2 periods (hold).
    // After cycle 199 it stops for 8: from age 6 periods on, damping only,
    // latched when the readings come back.
    let faults = [(179, Fault::Stale(4)), (199, Fault::Stale(8))];
    let r = run_with(&mut rt, &mut robot, 5.0, &faults);
    assert_eq!(r.cycles_by_mode["hold"], 2 + 3, "{r:?}");
    assert_eq!(r.stale_readings, 2 + 6);
    assert_eq!(r.cycles_by_mode["damp"], 250 - 205);
    let cmds = robot.commands();
    let policy = &cmds[181].1;
    assert_eq!(policy.kp, nominal().kp);
    for (_, c) in &cmds[182..184] {
        assert_eq!(c.q, policy.q, "hold: the last target");
        assert_eq!(c.kp, policy.kp);
        assert!(
            c.kd.iter().zip(&policy.kd).all(|(a, b)| a > b),
            "hold: damped"
        );
    }
    // Fresh again: the policy.
    assert_eq!(cmds[184].1.kp, nominal().kp);
    assert_ne!(cmds[184].1.kd, cmds[183].1.kd);
    let first_damp = cmds.iter().position(|(_, c)| c.kp[0] == 0.0).unwrap();
    assert_eq!(first_damp, 205, "age 6 periods > 5");
    damping_only(&robot, first_damp);
    // On the robot: no stiffness left. The joints sag under gravity and
    // the torques are the damping of that motion, far below what holding
    // the pose took.
    let torques = robot.torques();
    let mean_abs =
        |t: &[Vec<f64>]| t.iter().flatten().map(|x| x.abs()).sum::<f64>() / (t.len() * 29) as f64;
    let holding = mean_abs(&torques[150..180]);
    let after = mean_abs(&torques[torques.len() - 5..]);
    println!("mean |τ| holding {holding:.2} N·m, damping only {after:.2} N·m");
    assert!(after < 0.5 * holding);
}

#[test]
fn a_nan_reading_damps_at_once() {
    let (d, _) = raw_boxer(3);
    let mut robot = sim(2);
    let mut rt = boxer_runtime(constant(d, 0.0), &robot);
    let r = run_with(&mut rt, &mut robot, 3.4, &[(159, Fault::Nan)]);
    assert_eq!(r.nonfinite_readings, 1, "{r:?}");
    assert_eq!(r.cycles_by_mode["damp"], 10);
    damping_only(&robot, 160);
    assert!(
        r.events.iter().any(|e| e.contains("damping only")),
        "{:?}",
        r.events
    );
}

/// The opponent as motion capture would report it, with a NaN in its root
/// position from `bad_after` calls on.
struct NanOpponent {
    inner: SimOpponent,
    calls: u32,
    bad_after: u32,
}

impl PoseSource for NanOpponent {
    fn opponent(&mut self) -> Option<OpponentPose> {
        let mut p = self.inner.opponent()?;
        self.calls += 1;
        if self.calls > self.bad_after {
            p.root.root_pos.x = f64::NAN;
        }
        Some(p)
    }
}

#[test]
fn a_nan_observation_from_a_finite_reading_damps_at_once() {
    // The robot's reading is fine; the opponent's pose brings the NaN
    // into the observation (its opponent part) from cycle 170 on.
    let (d, _) = raw_boxer(8);
    let mut robot = sim(2);
    let mut rt = boxer_runtime(constant(d, 0.0), &robot);
    let mut opp = NanOpponent {
        inner: robot.opponent().unwrap(),
        calls: 0,
        bad_after: 170,
    };
    let r = rt.run(&mut robot, Some(&mut opp), 3.6, |_| false).unwrap();
    assert_eq!(r.nonfinite_readings, 0, "{r:?}");
    assert_eq!(r.nonfinite_observations, 1, "{r:?}");
    assert_eq!(r.cycles_by_mode["damp"], 10);
    damping_only(&robot, 170);
}

#[test]
fn a_nan_action_damps_at_once() {
    let (d, _) = raw_boxer(4);
    let mut robot = sim(2);
    let mut rt = boxer_runtime(constant(d, f32::NAN), &robot);
    let r = run(&mut rt, &mut robot, 0.1);
    assert_eq!(r.nonfinite_actions, 1, "{r:?}");
    assert_eq!(r.cycles_by_mode["damp"], 5);
    damping_only(&robot, 0);
}

#[test]
fn out_of_range_actions_stay_inside_the_envelope() {
    // An action of 1000 asks for targets 250 rad off the keyframe.
    let (d, _) = raw_boxer(5);
    let mut robot = sim(2);
    let mut rt = boxer_runtime(constant(d, 1000.0), &robot);
    let r = run(&mut rt, &mut robot, 4.0);
    let model = g1();
    let joints: Vec<_> = model.joints().cloned().collect();
    assert_eq!(r.cycles_by_mode["policy"], 50, "{r:?}");
    let cmds = robot.commands();
    for w in cmds.windows(2) {
        for (j, jt) in joints.iter().enumerate() {
            let step = (w[1].1.q[j] - w[0].1.q[j]).abs();
            assert!(step <= 0.3 + 1e-9, "rate limit: {} moved {step}", jt.name);
        }
    }
    for (_, c) in &cmds {
        for (j, jt) in joints.iter().enumerate() {
            let (lo, hi) = (jt.range[0] - 1e-9, jt.range[1] + 1e-9);
            assert!(
                c.q[j] >= lo && c.q[j] <= hi,
                "{}: target {}",
                jt.name,
                c.q[j]
            );
        }
    }
    assert!(
        r.clamps.joint_limit > 0 && r.clamps.rate > 0,
        "{:?}",
        r.clamps
    );
    // The torque bound, checked on the robot's own readings: each cycle's
    // PD torque at its reading, kp (q* − q) − kd q̇, is within the joint's
    // limit, unless the range or the rate limit (which come after it)
    // held the target back.
    let reads = robot.reads();
    let mut bounded = 0;
    for k in 1..cmds.len() {
        let (c, prev, s) = (&cmds[k].1, &cmds[k - 1].1, &reads[k].state);
        for (j, jt) in joints.iter().enumerate() {
            let tau = c.kp[j] * (c.q[j] - s.joint_pos[j]) - c.kd[j] * s.joint_vel[j];
            if tau.abs() <= jt.torque_limit * (1.0 + 1e-9) {
                bounded += 1;
                continue;
            }
            let at_range = c.q[j] <= jt.range[0] + 1e-9 || c.q[j] >= jt.range[1] - 1e-9;
            let at_rate = ((c.q[j] - prev.q[j]).abs() - 0.3).abs() < 1e-9;
            assert!(
                at_range || at_rate,
                "cycle {k}, {}: τ = {tau:.2} N·m",
                jt.name
            );
        }
    }
    // On the robot: the torques it produced. Control steps at 99 % of a
    // joint's limit or more (saturated) are few: the envelope asks for the
    // limit at most, at the start of each step.
    let torques = robot.torques();
    let saturated = torques
        .iter()
        .flat_map(|t| {
            t.iter()
                .zip(&joints)
                .map(|(x, j)| x.abs() >= 0.99 * j.torque_limit)
        })
        .filter(|&s| s)
        .count();
    let total = torques.len() * 29;
    println!(
        "out of range: clamps {:?}; commanded torque within limits on {bounded} of {} joint-cycles; saturated {saturated} of {total} joint-steps",
        r.clamps,
        (cmds.len() - 1) * 29
    );
    assert!(saturated * 20 < total, "{saturated} of {total}");
}

#[test]
fn a_late_cycle_is_counted_logged_and_skipped() {
    let (d, _) = raw_boxer(6);
    let mut robot = sim(2);
    let mut rt = boxer_runtime(constant(d, 0.0), &robot);
    // Cycle 160's command is sent two control steps late, a period after
    // its cycle's end: the robot runs on cycle 159's meanwhile.
    let r = run_with(&mut rt, &mut robot, 3.6, &[(159, Fault::Late(2))]);
    assert_eq!((r.late_cycles, r.skipped_periods), (1, 1), "{r:?}");
    assert!(
        r.events.iter().any(|e| e.contains("late")),
        "{:?}",
        r.events
    );
    let cmds = robot.commands();
    assert_eq!(
        cmds[160].0 - cmds[159].0,
        3,
        "two extra steps on the old command"
    );
    assert_eq!(
        cmds[161].0 - cmds[160].0,
        0,
        "the next cycle at the next boundary"
    );
    // Cycles go on at the period boundaries after it: 180 planned, the one
    // it overran skipped.
    assert_eq!(r.cycles, 179);
}

#[test]
fn the_gate_refuses_models_that_do_not_fit() {
    let robot = sim(2);
    let boxer = || Observer::boxer_task(robot.model()).unwrap();
    let cfg = RuntimeConfig::default;
    let (d, _) = raw_boxer(7);
    let err = |d: DeployPolicy, task: Task, cfg: RuntimeConfig| {
        Runtime::new(d, &robot, task, cfg).err().expect("refused")
    };
    let mut m = d.clone();
    m.meta.joint_names.swap(0, 1);
    assert!(matches!(
        err(m, boxer(), cfg()),
        GateError::JointOrder { index: 0, .. }
    ));
    let mut m = d.clone();
    m.meta.kp[3] *= 2.0;
    let e = err(m, boxer(), cfg());
    assert!(matches!(e, GateError::Value { what: "kp", .. }), "{e}");
    let mut m = d.clone();
    m.meta.control_dt = 0.01;
    assert!(matches!(err(m, boxer(), cfg()), GateError::Period { .. }));
    let mut m = d.clone();
    m.meta.robot = "h1".into();
    assert!(matches!(err(m, boxer(), cfg()), GateError::Robot { .. }));
    let mut m = d.clone();
    m.meta.obs_layout.pop();
    assert!(matches!(err(m, boxer(), cfg()), GateError::Layout { .. }));
    // A tracker needs a clip; a soft start shorter than 2 s is refused.
    let (t, _, _) = tracker_deploy(1);
    assert!(matches!(err(t, boxer(), cfg()), GateError::Task { .. }));
    let short = RuntimeConfig {
        blend_s: 1.0,
        ..RuntimeConfig::default()
    };
    assert!(matches!(err(d, boxer(), short), GateError::Config(_)));
}
