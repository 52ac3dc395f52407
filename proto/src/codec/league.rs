//! The league's messages: [`MatchResult`] (kind 16) and
//! [`ReservoirSamples`] (kind 17). Layout tables in [`crate::codec`].

use bytemuck::{Pod, Zeroable};

use super::error::{DecodeError, DecodeErrorKind};
use super::header::{DecodeLimits, HEADER_LEN, check_header};
use super::wire::{Encode, Reader, Writer, check_finite, check_zero, pad8, to_vec};
use crate::messages::{MatchResult, MessageKind, ReservoirSamples};

/// The most figures a match result carries.
pub const MAX_FIGURES: u32 = 64;

/// A match result's fixed part (message offsets 16..72); the agent and
/// opponent strings, then the figures, follow.
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, PartialEq)]
pub struct MatchHeader {
    pub actor_id: u32,
    pub steps: u32,
    pub run_id: u64,
    pub seq: u64,
    pub learner_version: u64,
    /// In `[0, 1]`.
    pub score: f32,
    /// 0 or 1.
    pub learner_seat: u32,
    pub agent_len: u32,
    pub opponent_len: u32,
    pub num_figures: u32,
    /// At least 1.
    pub episodes: u32,
}

/// One figure's fixed part; its name follows, padded.
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, PartialEq)]
pub struct FigureHeader {
    pub name_len: u32,
    /// Must be 0.
    pub reserved: u32,
    pub values: [f32; 2],
}

/// A reservoir batch's fixed part (message offsets 16..64); the agent
/// string, the observations and the actions follow.
#[repr(C)]
#[derive(Pod, Zeroable, Clone, Copy, Debug, PartialEq)]
pub struct SamplesHeader {
    pub actor_id: u32,
    pub num_samples: u32,
    pub run_id: u64,
    pub seq: u64,
    pub policy_version: u64,
    pub obs_dim: u32,
    pub action_dim: u32,
    pub agent_len: u32,
    /// Must be 0.
    pub reserved: u32,
}

const _: () = assert!(
    size_of::<MatchHeader>() == 56
        && size_of::<FigureHeader>() == 16
        && size_of::<SamplesHeader>() == 48
);

fn len32(n: usize, what: &str) -> u32 {
    u32::try_from(n).unwrap_or_else(|_| panic!("{what} exceeds u32"))
}

impl Encode for MatchResult {
    fn encoded_len(&self) -> usize {
        HEADER_LEN
            + size_of::<MatchHeader>()
            + pad8(self.agent.len())
            + pad8(self.opponent.len())
            + self
                .figures
                .iter()
                .map(|(n, _)| size_of::<FigureHeader>() + pad8(n.len()))
                .sum::<usize>()
    }

    fn encode_into(&self, buf: &mut [u8]) {
        let mut w = Writer::new(buf, MessageKind::MatchResult, self.encoded_len());
        w.pod(&MatchHeader {
            actor_id: self.actor_id,
            steps: self.steps,
            run_id: self.run_id,
            seq: self.seq,
            learner_version: self.learner_version,
            score: self.score,
            learner_seat: self.learner_seat,
            agent_len: len32(self.agent.len(), "MatchResult::agent"),
            opponent_len: len32(self.opponent.len(), "MatchResult::opponent"),
            num_figures: len32(self.figures.len(), "MatchResult::figures"),
            episodes: self.episodes,
        });
        w.padded(self.agent.as_bytes());
        w.padded(self.opponent.as_bytes());
        for (name, values) in &self.figures {
            w.pod(&FigureHeader {
                name_len: len32(name.len(), "a figure's name"),
                reserved: 0,
                values: *values,
            });
            w.padded(name.as_bytes());
        }
        w.finish();
    }
}

impl Encode for ReservoirSamples {
    fn encoded_len(&self) -> usize {
        HEADER_LEN
            + size_of::<SamplesHeader>()
            + pad8(self.agent.len())
            + pad8(4 * self.obs.len())
            + pad8(4 * self.actions.len())
    }

    /// # Panics
    /// If `obs` and `actions` do not hold the same number of rows of
    /// `obs_dim` and `action_dim`.
    fn encode_into(&self, buf: &mut [u8]) {
        let n = self.len();
        assert!(
            self.obs.len() == n * self.obs_dim as usize
                && self.actions.len() == n * self.action_dim as usize,
            "ReservoirSamples: {} observations of {} and {} actions of {} are not the same rows",
            self.obs.len(),
            self.obs_dim,
            self.actions.len(),
            self.action_dim
        );
        let mut w = Writer::new(buf, MessageKind::ReservoirSamples, self.encoded_len());
        w.pod(&SamplesHeader {
            actor_id: self.actor_id,
            num_samples: len32(n, "ReservoirSamples: samples"),
            run_id: self.run_id,
            seq: self.seq,
            policy_version: self.policy_version,
            obs_dim: self.obs_dim,
            action_dim: self.action_dim,
            agent_len: len32(self.agent.len(), "ReservoirSamples::agent"),
            reserved: 0,
        });
        w.padded(self.agent.as_bytes());
        w.padded(&self.obs);
        w.padded(&self.actions);
        w.finish();
    }
}

fn absurd(r: &Reader<'_>, claimed: u64, limit: u64, field: &'static str, at: usize) -> DecodeError {
    r.err(DecodeErrorKind::AbsurdLength { claimed, limit }, field, at)
}

/// Decodes a match result under [`DecodeLimits::default`].
pub fn decode_match(bytes: &[u8]) -> Result<MatchResult, DecodeError> {
    decode_match_with(bytes, &DecodeLimits::default())
}

/// Decodes a match result under `limits`: strings within
/// `max_string_bytes` and UTF-8, at most [`MAX_FIGURES`] figures, a
/// finite score in `[0, 1]`, finite figures, seat 0 or 1.
pub fn decode_match_with(bytes: &[u8], limits: &DecodeLimits) -> Result<MatchResult, DecodeError> {
    check_header(bytes, MessageKind::MatchResult, limits)?;
    let mut r = Reader::new(bytes, MessageKind::MatchResult);
    let h: MatchHeader = r.pod("match_header")?;
    check_finite(&r, &h.score.to_ne_bytes(), 4, "score", 48)?;
    if !(0.0..=1.0).contains(&h.score) {
        let kind = DecodeErrorKind::OutOfRange {
            value: h.score as f64,
            range: "[0, 1]",
        };
        return Err(r.err(kind, "score", 48));
    }
    if h.learner_seat > 1 {
        let kind = DecodeErrorKind::InvalidFlag {
            value: h.learner_seat,
        };
        return Err(r.err(kind, "learner_seat", 52));
    }
    if h.episodes == 0 {
        return Err(r.err(DecodeErrorKind::Zero, "episodes", 68));
    }
    for (field, at, len) in [("agent", 56, h.agent_len), ("opponent", 60, h.opponent_len)] {
        if len > limits.max_string_bytes {
            return Err(absurd(
                &r,
                len as u64,
                limits.max_string_bytes as u64,
                field,
                at,
            ));
        }
    }
    if h.num_figures > MAX_FIGURES {
        return Err(absurd(
            &r,
            h.num_figures as u64,
            MAX_FIGURES as u64,
            "num_figures",
            64,
        ));
    }
    let agent = r.string(h.agent_len, "agent")?.to_owned();
    let opponent = r.string(h.opponent_len, "opponent")?.to_owned();
    let mut figures = Vec::with_capacity(h.num_figures as usize);
    for _ in 0..h.num_figures {
        let at = r.pos();
        let f: FigureHeader = r.pod("figure")?;
        check_zero(&r, &f.reserved.to_ne_bytes(), "figure.reserved", at + 4)?;
        check_finite(
            &r,
            bytemuck::cast_slice(&f.values),
            4,
            "figure.values",
            at + 8,
        )?;
        if f.name_len > limits.max_string_bytes {
            let limit = limits.max_string_bytes as u64;
            return Err(absurd(&r, f.name_len as u64, limit, "figure.name", at));
        }
        figures.push((r.string(f.name_len, "figure.name")?.to_owned(), f.values));
    }
    r.finish()?;
    Ok(MatchResult {
        actor_id: h.actor_id,
        run_id: h.run_id,
        seq: h.seq,
        agent,
        learner_version: h.learner_version,
        learner_seat: h.learner_seat,
        opponent,
        episodes: h.episodes,
        score: h.score,
        steps: h.steps,
        figures,
    })
}

/// Decodes a reservoir batch under [`DecodeLimits::default`].
pub fn decode_samples(bytes: &[u8]) -> Result<ReservoirSamples, DecodeError> {
    decode_samples_with(bytes, &DecodeLimits::default())
}

/// Decodes a reservoir batch under `limits`: samples within `max_steps`,
/// dimensions within `max_dims` (at least 1), the agent within
/// `max_string_bytes`, every float finite; the arrays' sizes are checked
/// against the bytes present before anything is allocated.
pub fn decode_samples_with(
    bytes: &[u8],
    limits: &DecodeLimits,
) -> Result<ReservoirSamples, DecodeError> {
    check_header(bytes, MessageKind::ReservoirSamples, limits)?;
    let mut r = Reader::new(bytes, MessageKind::ReservoirSamples);
    let h: SamplesHeader = r.pod("samples_header")?;
    check_zero(&r, &h.reserved.to_ne_bytes(), "reserved", 60)?;
    if h.num_samples > limits.max_steps {
        let limit = limits.max_steps as u64;
        return Err(absurd(&r, h.num_samples as u64, limit, "num_samples", 20));
    }
    for (field, at, dim) in [("obs_dim", 48, h.obs_dim), ("action_dim", 52, h.action_dim)] {
        if dim == 0 {
            return Err(r.err(DecodeErrorKind::Zero, field, at));
        }
        if dim > limits.max_dims {
            return Err(absurd(&r, dim as u64, limits.max_dims as u64, field, at));
        }
    }
    if h.agent_len > limits.max_string_bytes {
        let limit = limits.max_string_bytes as u64;
        return Err(absurd(&r, h.agent_len as u64, limit, "agent", 56));
    }
    let n = h.num_samples as u64;
    let (obs_n, act_n) = (n * h.obs_dim as u64, n * h.action_dim as u64);
    let least = pad8(h.agent_len as usize) as u64 + 4 * (obs_n + act_n);
    if least > r.remaining() {
        return Err(r.truncated(least, "samples"));
    }
    let agent = r.string(h.agent_len, "agent")?.to_owned();
    let obs = to_vec(r.floats(obs_n, "obs")?);
    let actions = to_vec(r.floats(act_n, "actions")?);
    r.finish()?;
    Ok(ReservoirSamples {
        actor_id: h.actor_id,
        run_id: h.run_id,
        seq: h.seq,
        agent,
        policy_version: h.policy_version,
        obs_dim: h.obs_dim,
        action_dim: h.action_dim,
        obs,
        actions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::{Message, decode};

    fn result() -> MatchResult {
        MatchResult {
            actor_id: 3,
            run_id: 0xfeed,
            seq: 7,
            agent: "ls-nfsp".into(),
            learner_version: 41,
            learner_seat: 0,
            opponent: "avg-12".into(),
            episodes: 2,
            score: 0.5,
            steps: 1000,
            figures: vec![("hits".into(), [3.0, 1.0]), ("fell".into(), [0.0, 1.0])],
        }
    }

    fn samples() -> ReservoirSamples {
        ReservoirSamples {
            actor_id: 1,
            run_id: 9,
            seq: 1,
            agent: "a".into(),
            policy_version: 5,
            obs_dim: 3,
            action_dim: 2,
            obs: (0..9).map(|i| i as f32).collect(),
            actions: (0..6).map(|i| -(i as f32)).collect(),
        }
    }

    #[test]
    fn both_round_trip_canonically_through_the_generic_decoder() {
        let m = result();
        let b = m.encode_to_vec();
        assert_eq!(b.len() % 8, 0);
        assert_eq!(decode(&b).unwrap(), Message::Match(m.clone()));
        assert_eq!(decode_match(&b).unwrap().encode_to_vec(), b);
        let s = samples();
        let b = s.encode_to_vec();
        assert_eq!(decode(&b).unwrap(), Message::Samples(s.clone()));
        assert_eq!(decode_samples(&b).unwrap().len(), 3);
    }

    fn field(e: DecodeError) -> &'static str {
        e.field
    }

    #[test]
    fn hostile_match_results_are_refused_naming_the_field() {
        let mut m = result();
        m.score = 1.5;
        assert_eq!(
            field(decode_match(&m.encode_to_vec()).unwrap_err()),
            "score"
        );
        m.score = f32::NAN;
        assert_eq!(
            field(decode_match(&m.encode_to_vec()).unwrap_err()),
            "score"
        );
        let mut m = result();
        m.episodes = 0;
        assert_eq!(
            field(decode_match(&m.encode_to_vec()).unwrap_err()),
            "episodes"
        );
        let mut m = result();
        m.learner_seat = 2;
        assert_eq!(
            field(decode_match(&m.encode_to_vec()).unwrap_err()),
            "learner_seat"
        );
        let mut m = result();
        m.figures[1].1[0] = f32::INFINITY;
        assert_eq!(
            field(decode_match(&m.encode_to_vec()).unwrap_err()),
            "figure.values"
        );
        let mut m = result();
        m.figures = (0..65).map(|i| (format!("f{i}"), [0.0; 2])).collect();
        assert_eq!(
            field(decode_match(&m.encode_to_vec()).unwrap_err()),
            "num_figures"
        );
        // A string longer than the message claims to hold.
        let mut b = result().encode_to_vec();
        b[16 + 40..16 + 44].copy_from_slice(&5000u32.to_le_bytes());
        assert!(decode_match(&b).is_err());
    }

    #[test]
    fn hostile_reservoir_batches_are_refused_before_allocating() {
        let mut s = samples();
        s.obs[4] = f32::NAN;
        assert_eq!(
            field(decode_samples(&s.encode_to_vec()).unwrap_err()),
            "obs"
        );
        // 2^20 samples claimed in a message of a few dozen bytes.
        let mut b = samples().encode_to_vec();
        b[16 + 4..16 + 8].copy_from_slice(&(1u32 << 20).to_le_bytes());
        let e = decode_samples(&b).unwrap_err();
        assert!(matches!(e.kind, DecodeErrorKind::Truncated { .. }), "{e}");
        b[16 + 4..16 + 8].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(field(decode_samples(&b).unwrap_err()), "num_samples");
        let mut b = samples().encode_to_vec();
        b[16 + 32..16 + 36].copy_from_slice(&0u32.to_le_bytes());
        assert_eq!(field(decode_samples(&b).unwrap_err()), "obs_dim");
        // Trailing bytes.
        let mut b = samples().encode_to_vec();
        b.extend_from_slice(&[0; 8]);
        assert!(decode_samples(&b).is_err());
    }
}
