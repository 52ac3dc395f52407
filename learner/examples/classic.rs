//! Trains PPO on CartPole or Pendulum and prints the curve and the
//! evaluation: `cargo run --release -p striker-learner --example classic -- cartpole 200000 1`.
use striker_learner::classic::{preset, train_classic};
use striker_tasks::Classic;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let task = match args.get(1).map(String::as_str) {
        Some("pendulum") => Classic::Pendulum,
        _ => Classic::CartPole,
    };
    let steps: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let seed: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let (report, _) = train_classic(task, preset(task), steps, seed, |l| {
        if l.iteration % 10 == 0 {
            println!(
                "it {:4} steps {:7} return {:8.1} len {:6.1} kl {:.4} clip {:.3} ev {:.3} lr {:.1e} ent {:.3} {:.0} steps/s",
                l.iteration, l.env_steps, l.mean_return, l.mean_episode_length, l.approx_kl,
                l.clipfrac, l.explained_variance, l.learning_rate, l.entropy, l.steps_per_s
            );
        }
    })
    .unwrap();
    println!(
        "eval: mean {:.1} ± {:.1} (min {:.1}) over {} episodes; {} steps in {:.1} s",
        report.eval.mean_return,
        report.eval.std_return,
        report.eval.min_return,
        report.eval.episodes,
        report.env_steps,
        report.wall_s
    );
}
