//! Episode returns the learner can verify: recomputed from a run's
//! accepted chunks (their `rewards`, `terminated`, `truncated`), per env
//! id, across consecutive chunks of the run. An episode counts only when
//! the learner saw it start (the run's seq 0, or the step after a done
//! flag in a chunk it followed); after a chunk of the run that was not
//! accepted, or the run's first chunk mid-stream, the episodes under way
//! are not verifiable and are only counted as such. What a chunk claims
//! in its `episodes` field is compared, never used.

use super::accounting::Partial;
use striker_proto::TrajectoryChunk;

/// What one chunk's steps completed.
#[derive(Debug, Default, PartialEq)]
pub(super) struct Completed {
    /// (return, length) of each episode seen whole.
    pub verified: Vec<(f64, usize)>,
    /// Episodes that ended whose start was not seen.
    pub unverifiable: u64,
}

/// Follows the chunk `c` (already checked: shape and finite numbers,
/// distinct env ids) on from `partials`, the run's episodes in progress
/// sorted by env id. `continues`: `c` is the seq right after the chunk
/// `partials` were left by; else every episode under way starts unseen,
/// except at seq 0, where every env starts a fresh episode. `partials`
/// becomes the state after `c`: one entry per env of `c`.
pub(super) fn follow(
    partials: &mut Vec<Partial>,
    continues: bool,
    c: &TrajectoryChunk,
) -> Completed {
    let n = c.num_envs();
    let fresh = !continues && c.seq == 0;
    let mut cur: Vec<Partial> = c
        .env_ids
        .iter()
        .map(|&env_id| {
            let before = continues
                .then(|| partials.binary_search_by_key(&env_id, |p| p.env_id).ok())
                .flatten()
                .map(|i| partials[i]);
            before.unwrap_or(Partial {
                env_id,
                return_bits: 0f64.to_bits(),
                length: 0,
                start_seen: fresh,
            })
        })
        .collect();
    let mut out = Completed::default();
    for (i, &r) in c.rewards.iter().enumerate() {
        let p = &mut cur[i % n];
        p.return_bits = (f64::from_bits(p.return_bits) + r as f64).to_bits();
        p.length += 1;
        if c.terminated[i] || c.truncated[i] {
            if p.start_seen {
                out.verified
                    .push((f64::from_bits(p.return_bits), p.length as usize));
            } else {
                out.unverifiable += 1;
            }
            *p = Partial {
                env_id: p.env_id,
                return_bits: 0f64.to_bits(),
                length: 0,
                start_seen: true,
            };
        }
    }
    cur.sort_by_key(|p| p.env_id);
    *partials = cur;
    out
}

/// The chunk's claimed episodes differ from the verified ones (count, or
/// sum of returns beyond f32 rounding of each claim).
pub(super) fn claims_differ(c: &TrajectoryChunk, verified: &[(f64, usize)]) -> bool {
    if c.episodes.len() != verified.len() {
        return true;
    }
    let claimed: f64 = c.episodes.iter().map(|e| e.0 as f64).sum();
    let sum: f64 = verified.iter().map(|e| e.0).sum();
    let scale: f64 = verified.iter().map(|e| e.0.abs()).sum::<f64>() + 1.0;
    (claimed - sum).abs() > 1e-5 * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two envs over two chunks of 3 steps: env 7 ends an episode of
    /// return 1+2+3+4 across the chunk boundary; env 9 one inside each.
    fn chunks() -> [TrajectoryChunk; 2] {
        let mk = |seq, rewards: [f32; 6], done: [bool; 6]| TrajectoryChunk {
            seq,
            steps: 3,
            env_ids: vec![7, 9],
            rewards: rewards.to_vec(),
            terminated: done.to_vec(),
            truncated: vec![false; 6],
            ..TrajectoryChunk::default()
        };
        [
            // step-major: (t0 e7, t0 e9, t1 e7, t1 e9, t2 e7, t2 e9)
            mk(
                0,
                [1., 10., 2., 10., 3., 0.],
                [false, false, false, true, false, false],
            ),
            mk(
                1,
                [4., 5., 0., 5., 0., 0.],
                [true, false, false, true, false, false],
            ),
        ]
    }

    #[test]
    fn returns_follow_envs_across_chunks() {
        let [a, b] = chunks();
        let mut p = Vec::new();
        let first = follow(&mut p, false, &a);
        assert_eq!(first.verified, vec![(20.0, 2)]);
        let second = follow(&mut p, true, &b);
        assert_eq!(second.verified, vec![(10.0, 4), (10.0, 3)]);
        assert_eq!(second.unverifiable, 0);
    }

    #[test]
    fn episodes_after_a_gap_are_not_verified() {
        let [a, b] = chunks();
        let mut p = Vec::new();
        follow(&mut p, false, &a);
        // The chunk after a gap (not `continues`): env 7's episode and
        // env 9's started unseen.
        let after_gap = follow(&mut p, false, &b);
        assert_eq!(after_gap.verified, vec![]);
        assert_eq!(after_gap.unverifiable, 2);
    }

    #[test]
    fn forged_claims_are_detected() {
        let [mut a, _] = chunks();
        let mut p = Vec::new();
        let done = follow(&mut p, false, &a);
        a.episodes = vec![(20.0, 2)];
        assert!(!claims_differ(&a, &done.verified));
        a.episodes = vec![(500.0, 2)];
        assert!(claims_differ(&a, &done.verified));
    }
}
