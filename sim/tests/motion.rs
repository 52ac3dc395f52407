//! The motion library: LAFAN CSV import of the real G1 clips (read from
//! `shared/`, never copied), resampling, mirroring against FK, the
//! built-in boxing clips (limits, planted feet, punch geometry), the
//! binary cache and the inspect summary.

use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use striker_sim::motion::*;
use striker_sim::robot::{Kinematics, RobotModel, g1, link_min_z};

fn motions_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/motions/lafan1_g1")
}

fn model() -> &'static RobotModel {
    static M: OnceLock<RobotModel> = OnceLock::new();
    M.get_or_init(g1)
}

fn fight() -> &'static MotionClip {
    static C: OnceLock<MotionClip> = OnceLock::new();
    C.get_or_init(|| {
        load_lafan_csv(&motions_dir().join("fight1_subject2.csv"), model())
            .expect("fight clip loads")
    })
}

fn builtin() -> &'static MotionLibrary {
    static L: OnceLock<MotionLibrary> = OnceLock::new();
    L.get_or_init(|| MotionLibrary::builtin(model()))
}

fn link(name: &str) -> usize {
    model().link_index(name).expect("G1 link")
}

/// World position of a link on frame `i`.
fn at(clip: &MotionClip, i: usize, name: &str) -> Vector3<f64> {
    Kinematics::new(model()).forward(&clip.pose(i))[link(name)]
        .translation
        .vector
}

#[test]
fn real_lafan_clips_load_resampled_to_50_hz() {
    let c = fight();
    assert_eq!((c.name.as_str(), c.fps), ("fight1_subject2", CONTROL_FPS));
    // 7347 frames at 30 Hz span 7346/30 s; at 50 Hz that is floor(12243.3) + 1.
    assert_eq!(c.frames.len(), 12244);
    assert!((c.duration() - 7346.0 / 30.0).abs() < 0.02);
    let walk =
        load_lafan_csv(&motions_dir().join("walk1_subject1.csv"), model()).expect("walk loads");
    assert_eq!(
        walk.frames.len(),
        ((7839.0 / 30.0) * 50.0_f64).floor() as usize + 1
    );
    // The walk covers ground: its root path is metres long.
    assert!(inspect(&walk, model()).root_path_length_m > 10.0);
}

#[test]
fn real_lafan_files_stay_within_joint_limits() {
    let joints: Vec<_> = model().joints().collect();
    for file in ["fight1_subject2.csv", "walk1_subject1.csv"] {
        let text = std::fs::read_to_string(motions_dir().join(file)).expect("read");
        let raw = parse_lafan_csv(&text, file, model()).expect("parses");
        assert_eq!(raw.fps, LAFAN_FPS);
        let worst = raw
            .frames
            .iter()
            .flat_map(|f| {
                f.joints
                    .iter()
                    .zip(&joints)
                    .map(|(q, j)| (j.range[0] - q).max(q - j.range[1]))
            })
            .fold(f64::NEG_INFINITY, f64::max);
        // Measured: strictly inside every range (worst margin negative).
        assert!(worst <= 0.0, "{file}: worst excursion {worst} rad");
        assert!(worst < JOINT_LIMIT_TOLERANCE);
    }
}

#[test]
fn resampling_matches_the_raw_frames_at_shared_instants() {
    let text = std::fs::read_to_string(motions_dir().join("fight1_subject2.csv")).expect("read");
    let raw = parse_lafan_csv(&text, "fight1_subject2.csv", model()).expect("parses");
    let c = fight();
    // t = k/10 s is raw frame 3k and 50 Hz frame 5k.
    for k in (0..700).step_by(37) {
        let (a, b) = (&raw.frames[3 * k], &c.frames[5 * k]);
        assert!((a.root_pos - b.root_pos).norm() < 1e-9);
        assert!(a.root_quat.angle_to(&b.root_quat) < 1e-9);
        assert!(
            a.joints
                .iter()
                .zip(&b.joints)
                .all(|(x, y)| (x - y).abs() < 1e-9)
        );
    }
    // Velocities are central differences of the 50 Hz poses.
    let i = 4321;
    let (p, n) = (&c.frames[i - 1], &c.frames[i + 1]);
    let v = (n.root_pos - p.root_pos) * (CONTROL_FPS / 2.0);
    assert!((v - c.frames[i].root_lin_vel).norm() < 1e-9);
    let qd = (n.joints[3] - p.joints[3]) * (CONTROL_FPS / 2.0);
    assert!((qd - c.frames[i].joint_vel[3]).abs() < 1e-9);
    let w = (n.root_quat * p.root_quat.inverse()).scaled_axis() * (CONTROL_FPS / 2.0);
    assert!((w - c.frames[i].root_ang_vel).norm() < 1e-9);
}

#[test]
fn sign_flipped_csv_quaternions_give_smooth_angular_velocity() {
    let row = |q: [f64; 4]| {
        let mut cells = vec!["0".to_string(), "0".into(), "0.79".into()];
        cells.extend(q.iter().map(|v| v.to_string()));
        cells.extend(std::iter::repeat_n("0".to_string(), 29));
        cells.join(",")
    };
    let (s, c) = (0.05_f64.sin(), 0.05_f64.cos());
    let text = [
        row([0., 0., 0., 1.]),
        row([0., 0., -s, -c]),
        row([0., 0., (2.0 * 0.05_f64).sin(), (0.1_f64).cos()]),
    ]
    .join("\n");
    let clip = parse_lafan_csv(&text, "flip.csv", model()).expect("parses");
    // Yaw advances 0.1 rad per 1/30 s frame: 3 rad/s about +z everywhere.
    for f in &clip.frames {
        assert!(
            (f.root_ang_vel - Vector3::new(0.0, 0.0, 3.0)).norm() < 1e-9,
            "{:?}",
            f.root_ang_vel
        );
    }
    let mid = clip.sample(0.5 / LAFAN_FPS);
    assert!((mid.root_quat.angle() - 0.05).abs() < 1e-9);
}

#[test]
fn csv_file_errors_name_the_file_line_and_column() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bad.csv");
    let good = std::fs::read_to_string(motions_dir().join("fight1_subject2.csv")).expect("read");
    let mut lines: Vec<String> = good.lines().take(3).map(String::from).collect();
    let mut cells: Vec<&str> = lines[2].split(',').collect();
    cells[10] = "oops";
    lines[2] = cells.join(",");
    std::fs::write(&path, lines.join("\n")).expect("write");
    let e = load_lafan_csv(&path, model())
        .expect_err("bad cell")
        .to_string();
    assert!(e.contains("bad.csv:3:11: `oops` is not a number"), "{e}");
    std::fs::write(&path, "").expect("write");
    assert!(matches!(
        load_lafan_csv(&path, model()),
        Err(MotionError::Empty { .. })
    ));
    assert!(matches!(
        load_lafan_csv(&dir.path().join("missing.csv"), model()),
        Err(MotionError::Io { .. })
    ));
}

#[test]
fn slicing_the_fight_clip_keeps_rate_and_content() {
    let c = fight();
    let s = c.slice(10.0, 12.0).expect("inside");
    assert_eq!((s.frames.len(), s.fps), (101, CONTROL_FPS));
    assert_eq!(s.frames[0], c.frames[500]);
    assert_eq!(s.frames[100], c.frames[600]);
    assert!(c.slice(240.0, 300.0).is_err());
}

/// Largest distance between the FK of `mirror` and the reflected FK of
/// `clip`, every link matched to its left/right partner, over `frames`.
fn mirror_fk_error(
    model: &RobotModel,
    clip: &MotionClip,
    mirror: &MotionClip,
    frames: impl Iterator<Item = usize>,
) -> f64 {
    let kin = Kinematics::new(model);
    let partner: Vec<usize> = model
        .links
        .iter()
        .map(|l| {
            model
                .link_index(&mirror_name(&l.name))
                .expect("partner link")
        })
        .collect();
    let mut worst = 0.0_f64;
    for i in frames {
        let (a, b) = (kin.forward(&clip.pose(i)), kin.forward(&mirror.pose(i)));
        for (l, p) in partner.iter().enumerate() {
            let want = mirror_point(&a[l].translation.vector);
            worst = worst.max((b[*p].translation.vector - want).norm());
        }
    }
    worst
}

/// The G1 with every right-side link origin replaced by the exact mirror
/// of its left partner (the description differs by 1e-5 m at the
/// shoulders), to test the mirror maths to rounding error.
fn symmetrised_g1() -> RobotModel {
    let mut m = g1();
    for i in 0..m.links.len() {
        if m.links[i].name.starts_with("right") {
            let left = m
                .link_index(&mirror_name(&m.links[i].name))
                .expect("partner");
            let p = m.links[left].pos;
            m.links[i].pos = [p[0], -p[1], p[2]];
        }
    }
    m
}

#[test]
fn g1_link_origins_are_mirror_symmetric_to_1e_5_m() {
    let m = model();
    let worst = m
        .links
        .iter()
        .map(|l| {
            let twin = &m.links[m.link_index(&mirror_name(&l.name)).expect("partner")];
            (mirror_point(&Vector3::from(l.pos)) - Vector3::from(twin.pos)).norm()
        })
        .fold(0.0, f64::max);
    // Measured: 1e-5 m (right_shoulder_pitch_link y = -0.10021 vs +0.10022).
    assert!(worst > 0.0 && worst <= 1.0001e-5, "{worst}");
    assert!(MirrorTable::new(m).is_ok());
}

#[test]
fn mirroring_twice_is_the_identity() {
    for clip in std::iter::once(fight()).chain(&builtin().clips) {
        let twice = clip.mirrored(model()).mirrored(model());
        assert!(twice.name.ends_with("_mirror_mirror"));
        for (a, b) in clip.frames.iter().zip(&twice.frames) {
            // Sign flips are exact in IEEE arithmetic: bit-identical.
            assert_eq!(
                (a.root_pos, a.root_quat, &a.joints),
                (b.root_pos, b.root_quat, &b.joints)
            );
            assert_eq!(
                (a.root_lin_vel, a.root_ang_vel, &a.joint_vel),
                (b.root_lin_vel, b.root_ang_vel, &b.joint_vel)
            );
        }
    }
}

#[test]
fn mirrored_fk_is_the_mirror_image_of_fk() {
    let frames = || (0..fight().frames.len()).step_by(61);
    // Exact maths on a symmetrised model ...
    let sym = symmetrised_g1();
    let m = fight().mirrored(&sym);
    assert!(mirror_fk_error(&sym, fight(), &m, frames()) < 1e-9);
    // ... and on the real G1 within its 1e-5 m asymmetry plus lever arms.
    let m = fight().mirrored(model());
    let e = mirror_fk_error(model(), fight(), &m, frames());
    assert!(e < 3e-5, "fight clip mirror FK error {e} m");
    for clip in builtin()
        .clips
        .iter()
        .filter(|c| !c.name.ends_with("_mirror"))
    {
        let mirror = builtin()
            .get(&format!("{}_mirror", clip.name))
            .expect("mirror in library");
        let e = mirror_fk_error(model(), clip, mirror, 0..clip.frames.len());
        assert!(e < 3e-5, "{}: mirror FK error {e} m", clip.name);
        assert!(mirror_fk_error(&sym, clip, &clip.mirrored(&sym), 0..clip.frames.len()) < 1e-9);
    }
}

#[test]
fn mirror_velocities_are_consistent_with_mirrored_poses() {
    let m = fight().mirrored(model());
    let i = 777;
    let (p, n) = (&m.frames[i - 1], &m.frames[i + 1]);
    let w = (n.root_quat * p.root_quat.inverse()).scaled_axis() * (CONTROL_FPS / 2.0);
    assert!((w - m.frames[i].root_ang_vel).norm() < 1e-9);
    let v = (n.root_pos - p.root_pos) * (CONTROL_FPS / 2.0);
    assert!((v - m.frames[i].root_lin_vel).norm() < 1e-9);
}

/// Ground tolerance of the task: planted feet within 2 cm of z = 0 and
/// sliding less than 2 cm.
const FOOT_TOLERANCE: f64 = 0.02;

#[test]
fn builtin_library_is_every_clip_plus_its_mirror_at_50_hz() {
    let lib = builtin();
    let names: Vec<_> = lib.clips.iter().map(|c| c.name.clone()).collect();
    assert_eq!(names, builtin_names());
    assert_eq!(names.len(), 16);
    for base in [
        "guard", "jab", "cross", "hook", "uppercut", "slip", "step_in", "step_out",
    ] {
        assert!(
            lib.get(base).is_some() && lib.get(&format!("{base}_mirror")).is_some(),
            "{base}"
        );
    }
    let (guard, _) = guard_stance(model()).expect("G1 guard");
    for c in &lib.clips {
        assert_eq!(c.fps, CONTROL_FPS);
        assert!(
            (1.0..=3.0).contains(&c.duration()),
            "{}: {} s",
            c.name,
            c.duration()
        );
        // Starts and ends in the (possibly translated, mirrored) guard at
        // rest: minimum-jerk keys have zero velocity; the one-sided
        // difference on the first frame sees one 20 ms step of the ease-in.
        let want = if c.name.ends_with("_mirror") {
            MirrorTable::new(model())
                .expect("table")
                .mirror_joints(&guard.joints)
        } else {
            guard.joints.clone()
        };
        for f in [&c.frames[0], c.frames.last().expect("frames")] {
            assert!(
                f.joints
                    .iter()
                    .zip(&want)
                    .all(|(a, b)| (a - b).abs() < 1e-6),
                "{} not in guard",
                c.name
            );
            assert!(
                f.joint_vel.iter().all(|v| v.abs() < 0.5) && f.root_lin_vel.norm() < 0.05,
                "{}",
                c.name
            );
            assert!((f.root_pos.z - guard.root_pos.z).abs() < 1e-9);
        }
    }
    assert!(builtin_clip("haymaker", model()).is_err());
}

#[test]
fn builtin_clips_stay_strictly_within_joint_limits() {
    let joints: Vec<_> = model().joints().collect();
    for c in &builtin().clips {
        for (i, f) in c.frames.iter().enumerate() {
            for (q, j) in f.joints.iter().zip(&joints) {
                assert!(
                    *q >= j.range[0] && *q <= j.range[1],
                    "{} frame {i}: {} = {q}",
                    c.name,
                    j.name
                );
            }
        }
    }
}

#[test]
fn builtin_feet_stay_planted_and_steps_lift_and_travel() {
    let kin = Kinematics::new(model());
    for name in builtin_names().iter().filter(|n| !n.ends_with("_mirror")) {
        let b = builtin_clip(name, model()).expect("generates");
        assert_eq!(b.clip, *builtin().get(name).expect("in library"));
        for (side, foot) in FOOT_LINKS.iter().enumerate() {
            let l = link(foot);
            let mut anchor: Option<Vector3<f64>> = None;
            let (mut lift, mut start) = (0.0_f64, None);
            for (i, planted) in b.contacts.iter().enumerate() {
                let w = kin.forward(&b.clip.pose(i))[l];
                let z = link_min_z(model(), l, &w);
                // Flat: the foot frame stays aligned with the world.
                assert!(w.rotation.angle() < 1e-5, "{name} {foot} frame {i} tilted");
                let p = w.translation.vector;
                start.get_or_insert(p);
                if planted[side] {
                    assert!(
                        z.abs() < FOOT_TOLERANCE && z.abs() < 1e-5,
                        "{name} {foot} frame {i}: sole z {z}"
                    );
                    let a = *anchor.get_or_insert(p);
                    assert!(
                        (p - a).xy().norm() < FOOT_TOLERANCE && (p - a).xy().norm() < 1e-5,
                        "{name} {foot} slid"
                    );
                } else {
                    anchor = None;
                    lift = lift.max(z);
                }
            }
            let travel = (kin.forward(&b.clip.pose(b.clip.frames.len() - 1))[l]
                .translation
                .vector
                - start.expect("frames"))
            .x;
            if name.starts_with("step") {
                assert!((0.03..=0.05).contains(&lift), "{name} {foot} lift {lift}");
                assert!(
                    (0.10..=0.15).contains(&travel.abs()),
                    "{name} {foot} travel {travel}"
                );
            } else {
                assert!(
                    b.contacts.iter().all(|c| c[side]),
                    "{name}: {foot} always planted"
                );
            }
        }
        let root_dx =
            b.clip.frames.last().expect("frames").root_pos.x - b.clip.frames[0].root_pos.x;
        let want = match name.as_str() {
            "step_in" => 0.12,
            "step_out" => -0.12,
            _ => 0.0,
        };
        assert!(
            (root_dx - want).abs() < 1e-9,
            "{name}: root moved {root_dx}"
        );
    }
}

/// Head centre (the head collider sphere) of frame `i`.
fn head(clip: &MotionClip, i: usize) -> Vector3<f64> {
    let w = Kinematics::new(model()).forward(&clip.pose(i))[link("torso_link")];
    (w * Point3::new(0.0, 0.0, 0.43)).coords
}

#[test]
fn guard_holds_the_fists_in_front_of_the_chin() {
    let g = builtin().get("guard").expect("guard");
    for i in (0..g.frames.len()).step_by(10) {
        let torso = at(g, i, "torso_link");
        let h = head(g, i);
        for hand in ["left_wrist_yaw_link", "right_wrist_yaw_link"] {
            let p = at(g, i, hand);
            assert!(p.x - torso.x > 0.12, "{hand} not in front: {p:?}");
            // Chin height: 5–15 cm below the head centre.
            assert!(
                (0.05..0.15).contains(&(h.z - p.z)),
                "{hand} at z {} vs head {}",
                p.z,
                h.z
            );
            assert!((p.y - torso.y).abs() < 0.15, "{hand} wide: {p:?}");
        }
    }
}

/// Largest displacement of a link from frame 0, per axis sign.
fn reach(clip: &MotionClip, name: &str) -> (Vector3<f64>, Vector3<f64>) {
    let p0 = at(clip, 0, name);
    let ps: Vec<_> = (0..clip.frames.len())
        .map(|i| at(clip, i, name) - p0)
        .collect();
    let max = ps
        .iter()
        .fold(Vector3::repeat(f64::NEG_INFINITY), |a, p| a.sup(p));
    let min = ps
        .iter()
        .fold(Vector3::repeat(f64::INFINITY), |a, p| a.inf(p));
    (min, max)
}

fn peak_joint(clip: &MotionClip, joint: &str) -> f64 {
    let j = model().joint_index(joint).expect("joint");
    clip.frames
        .iter()
        .map(|f| f.joints[j])
        .fold(0.0, |a: f64, q| if q.abs() > a.abs() { q } else { a })
}

#[test]
fn punches_move_the_right_fist_the_right_way() {
    let lib = builtin();
    let (lh, rh) = ("left_wrist_yaw_link", "right_wrist_yaw_link");
    // Jab: the lead fist drives ≥ 0.2 m forward, to head height; the rear stays home.
    let jab = lib.get("jab").expect("jab");
    assert!(reach(jab, lh).1.x >= 0.2, "jab reach {:?}", reach(jab, lh));
    let peak = (0..jab.frames.len())
        .max_by(|a, b| at(jab, *a, lh).x.total_cmp(&at(jab, *b, lh).x))
        .expect("frames");
    assert!((head(jab, peak).z - at(jab, peak, lh).z).abs() < 0.2);
    assert!(reach(jab, rh).1.x < 0.05);
    // Cross: the rear fist, with the waist turning left.
    let cross = lib.get("cross").expect("cross");
    assert!(reach(cross, rh).1.x >= 0.2 && peak_joint(cross, "waist_yaw_joint") > 0.3);
    // Hook: the lead fist sweeps across (−y) at shoulder level with the waist turning right.
    let hook = lib.get("hook").expect("hook");
    let (lo, hi) = reach(hook, lh);
    assert!(
        lo.y < -0.04 && hi.x > 0.15 && lo.z > -0.12,
        "hook {lo:?} {hi:?}"
    );
    assert!(peak_joint(hook, "waist_yaw_joint") < -0.5);
    // Uppercut: the rear fist drops, then rises ≥ 0.25 m.
    let up = lib.get("uppercut").expect("uppercut");
    let z: Vec<f64> = (0..up.frames.len()).map(|i| at(up, i, rh).z).collect();
    let bottom = (0..z.len())
        .min_by(|a, b| z[*a].total_cmp(&z[*b]))
        .expect("frames");
    assert!(
        z[0] - z[bottom] > 0.1
            && z[bottom..].iter().cloned().fold(f64::MIN, f64::max) - z[bottom] > 0.25
    );
    // Slip: the head moves ≥ 10 cm sideways.
    let slip = lib.get("slip").expect("slip");
    let dy = (0..slip.frames.len())
        .map(|i| (head(slip, i) - head(slip, 0)).y.abs())
        .fold(0.0, f64::max);
    assert!(dy > 0.1, "slip moved the head {dy} m");
    // Southpaw jab leads with the right fist.
    assert!(reach(lib.get("jab_mirror").expect("mirror"), rh).1.x >= 0.2);
}

/// Largest absolute difference between two libraries' numbers.
fn max_diff(a: &MotionLibrary, b: &MotionLibrary) -> f64 {
    assert_eq!(a.clips.len(), b.clips.len());
    let mut worst = 0.0_f64;
    for (x, y) in a.clips.iter().zip(&b.clips) {
        assert_eq!(
            (&x.name, x.fps, x.frames.len()),
            (&y.name, y.fps, y.frames.len())
        );
        for (f, g) in x.frames.iter().zip(&y.frames) {
            let d = [
                (f.root_pos - g.root_pos).amax(),
                f.root_quat.angle_to(&g.root_quat),
                (f.root_lin_vel - g.root_lin_vel).amax(),
                (f.root_ang_vel - g.root_ang_vel).amax(),
            ];
            let j = f
                .joints
                .iter()
                .chain(&f.joint_vel)
                .zip(g.joints.iter().chain(&g.joint_vel));
            worst = d
                .into_iter()
                .chain(j.map(|(p, q)| (p - q).abs() / q.abs().max(1.0)))
                .fold(worst, f64::max);
        }
    }
    worst
}

#[test]
fn cache_round_trips_within_f32_precision() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("lib.stkmot");
    let mut lib = builtin().clone();
    lib.clips.push(fight().slice(30.0, 40.0).expect("slice"));
    write_cache(&lib, &path).expect("write");
    let back = read_cache(&path).expect("read");
    // f32 keeps 24 bits: relative 6e-8; positions of a few metres ~ 5e-7 m.
    let d = max_diff(&lib, &back);
    assert!(d < 1e-5, "round-trip error {d}");
    // Loading by path recognises the cache by its magic bytes.
    assert_eq!(MotionLibrary::load(&path, model()).expect("load"), back);
    // Re-encoding the decoded library is stable (only the quaternion
    // renormalisation may move the last f32 bit).
    let again = decode_cache(&encode_cache(&back), "again").expect("re-decode");
    assert!(max_diff(&back, &again) < 1e-6);
}

#[test]
fn corrupt_caches_fail_cleanly_with_the_reason() {
    let lib = MotionLibrary {
        clips: builtin().clips[..2].to_vec(),
    };
    let good = encode_cache(&lib);
    let err = |bytes: &[u8]| {
        decode_cache(bytes, "x.stkmot")
            .expect_err("must fail")
            .to_string()
    };
    // Every truncation fails, none panics.
    for n in (0..good.len()).step_by(97).chain([good.len() - 1]) {
        assert!(err(&good[..n]).starts_with("x.stkmot: "), "cut at {n}");
    }
    assert!(err(&good[..good.len() - 20]).contains("truncated"));
    assert!(err(b"NOTMOT\x01\0\0\0").contains("not a motion cache"));
    let mut v = good.clone();
    v[6] = 9;
    assert!(err(&v).contains("version 9, this build reads version 1"));
    // A flipped bit in a frame value is caught by the checksum.
    let mut v = good.clone();
    v[200] ^= 0x10;
    assert!(
        err(&v).contains("checksum mismatch") || err(&v).contains("frame"),
        "{}",
        err(&v)
    );
    // An absurd claimed frame count is checked against the bytes left, not allocated.
    let name_len = lib.clips[0].name.len();
    let frames_at = 6 + 4 + 4 + 4 + name_len + 8;
    let mut v = good.clone();
    v[frames_at..frames_at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    v[frames_at + 4..frames_at + 8].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = err(&v);
    assert!(e.contains("truncated") || e.contains("absurd"), "{e}");
    let mut v = good.clone();
    v[14..18].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(err(&v).contains("truncated: clip name needs 4294967295 bytes"));
    // Trailing junk.
    let mut v = good[..good.len() - 8].to_vec();
    v.extend_from_slice(&[0; 12]);
    assert!(err(&v).starts_with("x.stkmot: corrupt motion cache"));
    assert!(matches!(
        read_cache(Path::new("/nonexistent/lib.stkmot")),
        Err(MotionError::Io { .. })
    ));
}

#[test]
fn library_loads_a_csv_a_directory_or_rejects_other_files() {
    let dir = motions_dir();
    let lib = MotionLibrary::load(&dir, model()).expect("directory of CSVs");
    let names: Vec<_> = lib.clips.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["fight1_subject2", "walk1_subject1"]);
    assert_eq!(lib.clips[0], *fight());
    let one = MotionLibrary::load(&dir.join("walk1_subject1.csv"), model()).expect("one CSV");
    assert_eq!(one.clips, lib.clips[1..]);
    let mirrored = one.with_mirrors(model());
    assert_eq!(mirrored.clips[1].name, "walk1_subject1_mirror");
    let tmp = tempfile::tempdir().expect("tempdir");
    let e = MotionLibrary::load(tmp.path(), model()).expect_err("empty dir");
    assert!(e.to_string().contains("no .csv files"));
    let other = tmp.path().join("notes.txt");
    std::fs::write(&other, "hello").expect("write");
    assert!(matches!(
        MotionLibrary::load(&other, model()),
        Err(MotionError::UnknownFormat { .. })
    ));
}

#[test]
fn inspect_summarises_ranges_paths_and_limits() {
    let step = builtin().get("step_in").expect("step_in");
    let s = inspect(step, model());
    assert_eq!((s.frames, s.fps), (step.frames.len(), CONTROL_FPS));
    assert!((s.duration_s - step.duration()).abs() < 1e-12);
    // 0.12 m forward plus the pelvis's 1 cm dip and rise.
    assert!(
        (0.12..0.14).contains(&s.root_path_length_m),
        "{}",
        s.root_path_length_m
    );
    assert_eq!(s.joints.len(), 29);
    assert_eq!(s.joints[3].joint, "left_knee_joint");
    assert!(s.joints.iter().all(|r| r.min <= r.max));
    // Only the legs move fast in a step.
    let leg = ["hip", "knee", "ankle"]
        .iter()
        .any(|k| s.max_joint_velocity_joint.contains(k));
    assert!(
        s.max_joint_velocity > 0.1 && leg,
        "{} {}",
        s.max_joint_velocity,
        s.max_joint_velocity_joint
    );
    let json = serde_json::to_value(&s).expect("serialises");
    assert_eq!(json["name"], "step_in");
    // The real fight clip: fast, and some frames close to a limit.
    let f = inspect(fight(), model());
    assert!(
        f.max_joint_velocity > 5.0 && f.frames_near_limits > 0 && f.frames_near_limits < f.frames
    );
    let jab = inspect(builtin().get("jab").expect("jab"), model());
    assert_eq!(jab.frames_near_limits, 0);
}

#[test]
fn builtin_clips_chain_into_continuous_ten_second_clips() {
    let m = striker_sim::robot::g1();
    let lib = striker_sim::motion::MotionLibrary::builtin(&m);
    let long = lib.chained(10.0).unwrap();
    assert_eq!(long.clips.len(), lib.clips.len());
    for c in &long.clips {
        assert!(
            (c.duration() - 10.0).abs() < 1e-9,
            "{}: {} s",
            c.name,
            c.duration()
        );
        for w in c.frames.windows(2) {
            let dp = (w[1].root_pos - w[0].root_pos).norm();
            let dq = w[1].root_quat.angle_to(&w[0].root_quat);
            let dj = w[1]
                .joints
                .iter()
                .zip(&w[0].joints)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            // 50 Hz: no teleport of the root, no jump of a joint at the seams
            // (a punch moves a joint up to ~0.25 rad per frame).
            assert!(
                dp < 0.05 && dq < 0.1 && dj < 0.5,
                "{}: step {dp} m, {dq} rad, joint {dj}",
                c.name
            );
        }
    }
    // The root keeps the ground height of the clips (moved only on the ground).
    let z = |c: &striker_sim::motion::MotionClip| {
        c.frames.iter().map(|f| f.root_pos.z).fold(0.0, f64::max)
    };
    assert!((z(&long.clips[0]) - lib.clips.iter().map(z).fold(0.0, f64::max)).abs() < 0.05);
}

#[test]
fn chaining_clips_that_do_not_meet_names_the_seam() {
    let m = striker_sim::robot::g1();
    let lib = striker_sim::motion::MotionLibrary::builtin(&m);
    let jab = lib.get("jab").unwrap();
    let mid = jab.slice(0.0, jab.duration() / 2.0).unwrap();
    let e = striker_sim::motion::MotionClip::chain("bad", &[&mid, jab])
        .unwrap_err()
        .to_string();
    assert!(e.contains("after `jab`") && e.contains("jumps"), "{e}");
}
