//! LS-NFSP against naive self-play on the test game with a known answer
//! ([`striker_tasks::circle`]), fixed seeds: NFSP's average policies end
//! near the equilibrium (low exploitability) while naive self-play's
//! latest best responses stay pure and keep going round the circle
//! (exploitability near 1); fictitious self-play's mixture of snapshots
//! falls too; a budgeted PPO best response against the final strategies
//! earns what the exact formula says.

use striker_learner::nfsp::{
    CircleResult, CircleRun, Method, budgeted_best_response, policy_moves, train_circle,
};

/// Mean over the last quarter of the measurements of `f`.
fn tail(r: &CircleResult, f: impl Fn(&striker_learner::nfsp::CirclePoint) -> f64) -> f64 {
    let p = &r.points[r.points.len() * 3 / 4..];
    p.iter().map(f).sum::<f64>() / p.len() as f64
}

#[test]
fn nfsp_averages_approach_the_equilibrium_while_naive_self_play_cycles() {
    let nfsp = train_circle(&CircleRun::default(), |_| {}).unwrap();
    let naive = train_circle(
        &CircleRun {
            method: Method::NaiveSp,
            ..CircleRun::default()
        },
        |_| {},
    )
    .unwrap();
    for (name, r) in [("LS-NFSP", &nfsp), ("naive SP", &naive)] {
        for p in r.points.iter().step_by(20) {
            eprintln!(
                "{name} it {:4}: best responses {:.3} {:.3}, averages {:.3} {:.3}, red's move {:+.2} rad",
                p.iteration, p.br[0], p.br[1], p.avg[0], p.avg[1], p.br_angle
            );
        }
    }
    let nfsp_avg = tail(&nfsp, |p| (p.avg[0] + p.avg[1]) / 2.0);
    let nfsp_br = tail(&nfsp, |p| (p.br[0] + p.br[1]) / 2.0);
    let naive_br = tail(&naive, |p| (p.br[0] + p.br[1]) / 2.0);
    eprintln!(
        "last quarter: LS-NFSP averages {nfsp_avg:.3} (its best responses {nfsp_br:.3}), naive SP latest {naive_br:.3}"
    );
    assert!(
        nfsp_avg < 0.15,
        "LS-NFSP's averages: exploitability {nfsp_avg:.3}"
    );
    assert!(
        naive_br > 0.8,
        "naive SP's latest: exploitability {naive_br:.3}"
    );
    // Naive SP cycles: red's move keeps travelling round the circle.
    let turned: f64 = naive
        .points
        .windows(2)
        .map(|w| {
            let d = w[1].br_angle - w[0].br_angle;
            d.sin().atan2(d.cos()).abs()
        })
        .sum();
    assert!(
        turned > 4.0 * std::f64::consts::PI,
        "naive SP's move travelled {turned:.1} rad"
    );

    // A budgeted best response earns about the exact exploitability.
    let exact_avg = nfsp.points.last().unwrap().avg[0];
    let exact_br = naive.points.last().unwrap().br[0];
    let vs_avg =
        budgeted_best_response(policy_moves(nfsp.avg[0].clone().unwrap().policy, 7), 150, 1)
            .unwrap();
    let vs_br = budgeted_best_response(policy_moves(naive.br[0].clone(), 7), 150, 1).unwrap();
    eprintln!(
        "budgeted best response: {vs_avg:.3} against NFSP's average (exact {exact_avg:.3}), {vs_br:.3} against naive SP's latest (exact {exact_br:.3})"
    );
    assert!(vs_avg < exact_avg + 0.1, "{vs_avg} vs {exact_avg}");
    assert!((vs_br - exact_br).abs() < 0.1, "{vs_br} vs {exact_br}");
}
