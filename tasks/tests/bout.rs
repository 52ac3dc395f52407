//! Bouts between seat controllers: the clip replayer (the scripted boxer)
//! lands its punches on the standing opponent, the tally's per-seat figures
//! swap with the corners, and a recorded bout is a replay of every step.

use striker_sim::motion::MotionLibrary;
use striker_sim::robot::g1;
use striker_tasks::bout::{BoutRecord, Tally, clip_opponent, play_bout};
use striker_tasks::boxing::{BoxingConfig, BoxingEnv, Corner};
use striker_tasks::{ConstantAction, ScriptError, SeatController};

/// `d` m apart, facing each other, a 4 s clock.
fn config(d: f64) -> BoxingConfig {
    let mut c = BoxingConfig {
        spawn_distance: [d, d],
        spawn_heading_deg: 0.0,
        ..BoxingConfig::default()
    };
    c.arena.bout.max_seconds = 4.0;
    c
}

const COMBO: [&str; 3] = ["guard", "jab", "cross"];

/// The scripted boxer in corner `boxer`, the standing opponent in the other.
fn bout(boxer: usize, rec: Option<&mut striker_sim::record::Recorder>) -> BoutRecord {
    let model = g1();
    let cfg = config(0.7);
    let lib = MotionLibrary::builtin(&model);
    let (scripted, mut replayer) = clip_opponent(&model, &cfg, &lib, &COMBO).unwrap();
    let mut standing = ConstantAction(vec![0.0; 29]);
    let mut corners = [Corner::Standing, Corner::Standing];
    corners[boxer] = scripted;
    let mut env = BoxingEnv::new(&model, cfg, corners, 5).unwrap();
    let controllers: [&mut dyn SeatController; 2] = match boxer {
        0 => [&mut replayer, &mut standing],
        _ => [&mut standing, &mut replayer],
    };
    play_bout(&mut env, controllers, rec).unwrap()
}

#[test]
fn the_scripted_boxer_lands_punches_from_either_corner() {
    for boxer in 0..2 {
        let b = bout(boxer, None);
        eprintln!(
            "boxer in corner {boxer}: {:?}, hits {:?}",
            b.end,
            b.metrics.iter().map(|m| m.hits).collect::<Vec<_>>()
        );
        let other = 1 - boxer;
        assert!(
            b.metrics[boxer].hits >= 1,
            "the jab and the cross reach at 0.7 m"
        );
        assert_eq!(
            b.metrics[other].hits, 0,
            "the standing opponent never punches"
        );
        assert!(b.hits.iter().all(|h| h.attacker == boxer));
        assert_eq!(b.terms[boxer].hits, b.metrics[boxer].hits as f64);
        assert_eq!(b.terms[other].hits_taken, b.terms[boxer].hits);
    }
}

#[test]
fn the_tally_swaps_exactly_with_the_corners() {
    let a = bout(0, None);
    let mut b = a.clone();
    b.metrics.swap(0, 1);
    b.terms.swap(0, 1);
    b.end.winner = a.end.winner.map(|w| 1 - w);
    b.end.fallen = a.end.fallen.iter().map(|r| 1 - r).collect();
    let (mut ta, mut tb) = (Tally::default(), Tally::default());
    for _ in 0..3 {
        ta.add(&a);
        tb.add(&b);
    }
    assert_eq!(ta.bouts, 3);
    assert_eq!(ta.seconds, tb.seconds);
    assert_eq!((ta.seat(0), ta.seat(1)), (tb.seat(1), tb.seat(0)));
    let red = ta.seat(0);
    assert_eq!(red.hits_per_bout, a.metrics[0].hits as f64);
    assert_eq!(
        red.hits_per_minute,
        a.metrics[0].hits as f64 / (a.end.time / 60.0)
    );
    let won = a.end.winner == Some(0);
    assert_eq!(
        (red.wins, red.losses),
        (3 * won as usize, 3 * (a.end.winner == Some(1)) as usize)
    );
}

#[test]
fn a_recorded_bout_holds_every_step_and_its_hits() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bout.mcap");
    let model = g1();
    let visuals = striker_sim::record::RobotVisual::bout_pair();
    let mut rec = striker_sim::record::Recorder::create(&path, &model, &visuals).unwrap();
    let b = bout(0, Some(&mut rec));
    rec.finish().unwrap();
    let s = striker_sim::record::summarize(&path).unwrap();
    assert_eq!(s.frames as f64, (b.end.time / 0.02).round());
    let text = serde_json::to_string(&s).unwrap();
    assert!(text.contains("hit: red"), "{text}");
}

#[test]
fn a_clip_replayer_names_what_it_cannot_play() {
    let model = g1();
    let lib = MotionLibrary::builtin(&model);
    let err = |names: &[&str]| match clip_opponent(&model, &config(1.0), &lib, names) {
        Err(e) => e,
        Ok(_) => panic!("{names:?} accepted"),
    };
    assert!(matches!(err(&["guard", "moonwalk"]), ScriptError::MissingClip(n) if n == "moonwalk"));
    assert!(matches!(err(&[]), ScriptError::NoClips));
}
