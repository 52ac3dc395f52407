//! Rapier against MuJoCo on the same model, start state and scripted joint
//! targets: link trajectories agree within a stated tolerance over the
//! first second, and the qualitative outcomes over 10 s are the same (who
//! is hit, who falls, who wins).
//! Needs the `mujoco` feature.
#![cfg(feature = "mujoco")]

mod common;

use striker_sim::arena::{Arena, ArenaConfig, BoutEnd, Controller, EngineKind};
use striker_sim::robot::g1;

/// Link-position tolerance over the first second, m. The engines differ in
/// contact model (rapier: rigid contacts with PGS; MuJoCo: soft contacts
/// with a few mm of penetration), integrator and f32 vs f64. Measured:
/// 0.026 m, at the striking hand as it meets the opponent.
const LINK_TOLERANCE_M: f64 = 0.04;

fn arena(engine: EngineKind, start_distance: f64) -> Arena {
    let cfg = ArenaConfig {
        start_distance,
        engine,
        ..ArenaConfig::default()
    };
    Arena::new(&g1(), cfg, 7).unwrap()
}

/// One jab with the left hand (reach in 0.3 s, hold 0.5 s, retract in
/// 0.3 s), then the guard pose for the rest of the run. From 0.65 m it
/// lands and knocks the opponent down (the striker falls with it).
fn jab(a: &Arena, step: usize) -> Vec<f64> {
    let t = step as f64 / 50.0;
    let amount = if t < 0.3 {
        t / 0.3
    } else if t < 0.8 {
        1.0
    } else if t < 1.1 {
        1.0 - (t - 0.8) / 0.3
    } else {
        0.0
    };
    common::punch_pose(a, amount)
}

struct Run {
    /// Link positions of both robots at each control step of the first second.
    links: Vec<Vec<[f64; 3]>>,
    hits: usize,
    end: Option<BoutEnd>,
    /// Pelvis heights when the bout ended.
    pelvis_z: [f64; 2],
}

fn run(engine: EngineKind, seconds: f64) -> Run {
    let mut a = arena(engine, 0.65);
    a.set_controller(0, Controller::Stiff);
    let mut out = Run {
        links: Vec::new(),
        hits: 0,
        end: None,
        pelvis_z: [0.0; 2],
    };
    for step in 0..(seconds * 50.0) as usize {
        let q = jab(&a, step);
        let info = a.step(&[&q, &[]]).unwrap();
        out.hits += info.hits.len();
        if info.end.is_some() && out.end.is_none() {
            out.end = info.end;
            out.pelvis_z = [a.state(0).root_pos.z, a.state(1).root_pos.z];
        }
        if step < 50 {
            let poses: Vec<[f64; 3]> = (0..2)
                .flat_map(|r| a.link_poses(r).iter().map(|p| p.translation.vector.into()))
                .collect();
            out.links.push(poses);
        }
    }
    out
}

#[test]
fn link_trajectories_agree_for_a_second_and_outcomes_match_over_ten() {
    let r = run(EngineKind::Rapier, 10.0);
    let m = run(EngineKind::Mujoco, 10.0);
    let mut worst = (0.0, 0, 0);
    for (step, (a, b)) in r.links.iter().zip(&m.links).enumerate() {
        for (link, (p, q)) in a.iter().zip(b).enumerate() {
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            if d > worst.0 {
                worst = (d, step, link);
            }
        }
    }
    let names = &g1().links;
    let n = names.len();
    println!(
        "largest link deviation over the first second: {:.4} m (step {}, robot {}, {})",
        worst.0,
        worst.1,
        worst.2 / n,
        names[worst.2 % n].name
    );
    println!(
        "10 s: rapier {} hits, pelvis {:?}, {:?}; mujoco {} hits, pelvis {:?}, {:?}",
        r.hits, r.pelvis_z, r.end, m.hits, m.pelvis_z, m.end
    );
    assert!(worst.0 < LINK_TOLERANCE_M, "deviation {} m", worst.0);
    assert!(
        r.hits > 0 && m.hits > 0,
        "hits: rapier {}, mujoco {}",
        r.hits,
        m.hits
    );
    // The jab knocks the opponent down in both engines, at about the same time.
    let (re, me) = (
        r.end.expect("rapier: no knockdown"),
        m.end.expect("mujoco: no knockdown"),
    );
    assert_eq!(
        (re.reason, re.winner, &re.fallen),
        (me.reason, me.winner, &me.fallen)
    );
    assert!((re.time - me.time).abs() < 0.25, "{re:?} vs {me:?}");
    // The striker follows through and goes down on top of the opponent in
    // both (pelvis ~0.2 m, the opponent's ~0.07 m).
    for k in 0..2 {
        assert!(
            (r.pelvis_z[k] - m.pelvis_z[k]).abs() < 0.1,
            "{:?} vs {:?}",
            r.pelvis_z,
            m.pelvis_z
        );
    }
}

#[test]
fn a_limp_robot_falls_in_both_engines_unhit_a_draw() {
    for engine in [EngineKind::Rapier, EngineKind::Mujoco] {
        let mut a = arena(engine, 1.5);
        a.set_controller(1, Controller::Limp);
        let end = (0..500)
            .find_map(|_| a.step(&[&[], &[]]).unwrap().end)
            .unwrap_or_else(|| panic!("{engine}: the limp robot stayed up"));
        assert_eq!(
            (end.reason, end.winner, &end.fallen),
            (
                striker_sim::arena::EndReason::FallWithoutHit,
                None,
                &vec![1]
            ),
            "{engine}: {end:?}"
        );
        println!("{engine}: limp robot down at {:.2} s", a.time());
    }
}
