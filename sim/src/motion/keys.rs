//! Keyframes of the built-in boxing clips (orthodox: left lead), G1 joint
//! names, radians, seconds, metres.
//!
//! G1 arm conventions used below (verified by FK in `tests/motion.rs`):
//! shoulder pitch < 0 swings the upper arm forward/up; the elbow at 0 holds
//! the forearm at a right angle to the upper arm, `+π/2` straightens it and
//! negative values fold the fist up towards the shoulder; left shoulder
//! roll > 0 (right < 0) lifts the arm sideways; waist yaw > 0 turns the
//! chest to the left (brings the right shoulder forward); waist roll > 0
//! tilts the head towards −y.

/// One keyframe. Joints not named take the guard value; legs are solved.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Key {
    /// Time from the clip start, s.
    pub t: f64,
    /// Absolute values of upper-body joints that differ from the guard.
    pub joints: &'static [(&'static str, f64)],
    /// Pelvis offset from the guard stance `[dx, dy, dz]` (m) and yaw (rad).
    pub pelvis: [f64; 4],
    /// Foot `[dx, dy]` offsets from their guard positions, left then right.
    pub feet: [[f64; 2]; 2],
}

/// Half the fore-aft distance between the feet in guard (left ahead), m.
pub(crate) const STANCE_HALF_LENGTH: f64 = 0.09;
/// Half the lateral distance between the ankle centres in guard, m.
pub(crate) const STANCE_HALF_WIDTH: f64 = 0.13;
/// How much lower the pelvis sits than in the `knees_bent` keyframe (so the
/// staggered feet are reached with bent knees), m.
pub(crate) const STANCE_SINK: f64 = 0.02;
/// Peak foot lift during a step, m.
pub(crate) const STEP_LIFT: f64 = 0.04;
/// Step length of step_in / step_out, m.
const STEP: f64 = 0.12;

/// Guard: fists up in front of the chin, elbows bent and tucked, chest
/// turned slightly right so the lead shoulder is forward.
pub(crate) const GUARD_ARMS: &[(&str, f64)] = &[
    ("waist_yaw_joint", -0.15),
    ("left_shoulder_pitch_joint", -1.0),
    ("left_shoulder_roll_joint", 0.15),
    ("left_shoulder_yaw_joint", 0.0),
    ("left_elbow_joint", -0.6),
    ("right_shoulder_pitch_joint", -1.0),
    ("right_shoulder_roll_joint", -0.15),
    ("right_shoulder_yaw_joint", 0.0),
    ("right_elbow_joint", -0.6),
];

const NONE: &[(&str, f64)] = &[];
const P0: [f64; 4] = [0.0; 4];
const F0: [[f64; 2]; 2] = [[0.0; 2]; 2];

/// A key with only joint overrides (pelvis and feet in guard).
const fn arms(t: f64, joints: &'static [(&'static str, f64)], pelvis: [f64; 4]) -> Key {
    Key {
        t,
        joints,
        pelvis,
        feet: F0,
    }
}

const GUARD: &[Key] = &[
    arms(0.0, NONE, P0),
    arms(
        1.0,
        &[("left_elbow_joint", -0.65), ("right_elbow_joint", -0.65)],
        [0.0, 0.0, -0.015, 0.0],
    ),
    arms(2.0, NONE, P0),
];

const JAB_OUT: &[(&str, f64)] = &[
    ("waist_yaw_joint", -0.35),
    ("left_shoulder_pitch_joint", -1.55),
    ("left_shoulder_roll_joint", 0.4),
    ("left_elbow_joint", 1.5),
];
const JAB: &[Key] = &[
    arms(0.0, NONE, P0),
    arms(0.3, JAB_OUT, [0.04, 0.0, -0.01, -0.05]),
    arms(0.45, JAB_OUT, [0.04, 0.0, -0.01, -0.05]),
    arms(1.0, NONE, P0),
    arms(1.2, NONE, P0),
];

const CROSS_OUT: &[(&str, f64)] = &[
    ("waist_yaw_joint", 0.45),
    ("right_shoulder_pitch_joint", -1.55),
    ("right_shoulder_roll_joint", -0.4),
    ("right_elbow_joint", 1.5),
];
const CROSS: &[Key] = &[
    arms(0.0, NONE, P0),
    arms(0.35, CROSS_OUT, [0.03, 0.0, -0.01, 0.15]),
    arms(0.5, CROSS_OUT, [0.03, 0.0, -0.01, 0.15]),
    arms(1.1, NONE, P0),
    arms(1.3, NONE, P0),
];

const HOOK: &[Key] = &[
    arms(0.0, NONE, P0),
    arms(
        0.25,
        &[
            ("waist_yaw_joint", 0.05),
            ("left_shoulder_pitch_joint", -0.7),
            ("left_shoulder_roll_joint", 0.8),
            ("left_elbow_joint", -0.2),
        ],
        [0.0, 0.0, -0.01, 0.05],
    ),
    arms(
        0.55,
        &[
            ("waist_yaw_joint", -0.7),
            ("left_shoulder_pitch_joint", -0.4),
            ("left_shoulder_roll_joint", 1.3),
            ("left_elbow_joint", 0.0),
        ],
        [0.0, 0.0, -0.02, -0.15],
    ),
    arms(1.1, NONE, P0),
    arms(1.3, NONE, P0),
];

const UPPERCUT: &[Key] = &[
    arms(0.0, NONE, P0),
    arms(
        0.3,
        &[
            ("waist_yaw_joint", 0.2),
            ("right_shoulder_pitch_joint", -0.4),
            ("right_elbow_joint", 0.4),
        ],
        [0.0, 0.0, -0.04, 0.05],
    ),
    arms(
        0.6,
        &[
            ("waist_yaw_joint", 0.35),
            ("right_shoulder_pitch_joint", -1.6),
            ("right_shoulder_roll_joint", -0.1),
            ("right_elbow_joint", -0.9),
        ],
        [0.02, 0.0, 0.0, 0.1],
    ),
    arms(1.2, NONE, P0),
    arms(1.4, NONE, P0),
];

const SLIP_OUT: &[(&str, f64)] = &[("waist_roll_joint", 0.3), ("waist_yaw_joint", 0.0)];
const SLIP: &[Key] = &[
    arms(0.0, NONE, P0),
    arms(0.35, SLIP_OUT, [0.0, -0.03, -0.05, 0.0]),
    arms(0.55, SLIP_OUT, [0.0, -0.03, -0.05, 0.0]),
    arms(1.1, NONE, P0),
    arms(1.3, NONE, P0),
];

/// Pelvis offsets and foot offsets for a two-phase step of `d` metres:
/// the lead foot (`first`) steps, the pelvis follows, the other foot closes.
const fn step(d: f64, first: usize) -> [Key; 5] {
    let mut half = F0;
    half[first] = [d, 0.0];
    let full = [[d, 0.0], [d, 0.0]];
    [
        arms(0.0, NONE, P0),
        Key {
            t: 0.5,
            joints: NONE,
            pelvis: [0.6 * d, 0.0, -0.01, 0.0],
            feet: half,
        },
        Key {
            t: 1.0,
            joints: NONE,
            pelvis: [d, 0.0, -0.01, 0.0],
            feet: full,
        },
        Key {
            t: 1.3,
            joints: NONE,
            pelvis: [d, 0.0, 0.0, 0.0],
            feet: full,
        },
        Key {
            t: 1.5,
            joints: NONE,
            pelvis: [d, 0.0, 0.0, 0.0],
            feet: full,
        },
    ]
}
const STEP_IN: [Key; 5] = step(STEP, 0);
const STEP_OUT: [Key; 5] = step(-STEP, 1);

/// Every built-in clip, by name, in library order.
pub(crate) const CLIPS: &[(&str, &[Key])] = &[
    ("guard", GUARD),
    ("jab", JAB),
    ("cross", CROSS),
    ("hook", HOOK),
    ("uppercut", UPPERCUT),
    ("slip", SLIP),
    ("step_in", &STEP_IN),
    ("step_out", &STEP_OUT),
];
