//! Steps one `TrackerEnv` (built-in boxing clips, randomisation on, the
//! engine of the default config: rapier) with the reference-replay action
//! and prints env steps per second on one thread.
//!
//! `cargo run --release -p striker-learner --example tracker_speed [steps]`

use std::time::Instant;
use striker_sim::motion::MotionLibrary;
use striker_tasks::Env;
use striker_tasks::tracker::{TrackerConfig, TrackerEnv};

fn main() {
    let steps: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5000);
    let model = striker_sim::robot::g1();
    let config = TrackerConfig::default();
    let scale = config.action_scale as f32;
    let mut env = TrackerEnv::new(&model, MotionLibrary::builtin(&model), config, 1)
        .expect("tracker env builds");
    let mut obs = vec![0.0; env.obs_dim()];
    let mut action = vec![0.0; 29];
    env.reset(&mut obs);
    let (mut episodes, mut reward) = (1u64, 0.0f64);
    let t0 = Instant::now();
    for _ in 0..steps {
        for (a, o) in action.iter_mut().zip(&obs[93..122]) {
            *a = o / scale;
        }
        let s = env.step_one(&action, &mut obs);
        reward += f64::from(s.reward);
        if s.done() {
            env.reset(&mut obs);
            episodes += 1;
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let t = env.arena().timings();
    println!(
        "{steps} steps, {episodes} episodes in {secs:.2} s: {:.0} env steps/s \
         (physics {:.0} %), mean reward {:.3}",
        steps as f64 / secs,
        100.0 * t.physics_s / secs,
        reward / steps as f64
    );
}
