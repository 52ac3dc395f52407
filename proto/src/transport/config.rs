//! Which transport a service uses and how it is sized: the `[transport]`
//! section of a run's configuration.
//!
//! ```toml
//! [transport]
//! kind = "iceoryx2"          # "inproc" | "iceoryx2" | "zenoh"
//! [transport.iceoryx2]
//! prefix = "striker"
//! publish_timeout_ms = 2000
//! [transport.zenoh]
//! connect = ["tcp/learner-host:7447"]
//! ```

use super::{InProcConfig, InProcTransport, Transport, TransportError};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Duration;

/// The transport of a service.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransportConfig {
    /// Which implementation [`open`] builds. Default `inproc`.
    pub kind: TransportKind,
    /// Used when `kind = "inproc"`.
    pub inproc: InProcConfig,
    /// Used when `kind = "iceoryx2"`.
    pub iceoryx2: Iceoryx2Config,
    /// Used when `kind = "zenoh"` (a build with the `zenoh` feature; see
    /// [`super::zenoh::ZenohConfig`]).
    #[cfg(feature = "zenoh")]
    pub zenoh: super::zenoh::ZenohConfig,
}

/// The transport implementations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TransportKind {
    /// Threads of one process ([`InProcTransport`]).
    #[default]
    InProc,
    /// Processes of one host, shared memory (`Iceoryx2Transport`, feature
    /// `iceoryx2`).
    Iceoryx2,
    /// Across hosts (feature `zenoh`).
    Zenoh,
}

/// Sizes and names of the iceoryx2 shared-memory transport. All processes
/// of a run must use the same values: iceoryx2 refuses to open a service
/// created with other limits.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Iceoryx2Config {
    /// Names this run's shared-memory resources: every segment, state file
    /// and node of the run carries it (as iceoryx2's file prefix
    /// `iox2_<prefix>_`), so runs with different prefixes never see each
    /// other and their dead nodes are counted and cleaned apart. ASCII
    /// letters, digits and `-` (no `_`, which ends the prefix in file
    /// names); at most 64 characters. Default "striker".
    pub prefix: String,
    /// Actor processes: publishers of the trajectory and control channels,
    /// subscribers of the policy channel. Default 64.
    pub max_actors: usize,
    /// Learner-side processes: subscribers of trajectory/control and
    /// publishers of policy (2 lets a restarted learner come up before the
    /// old one's ports are cleaned, or a monitor listen in). Default 2.
    pub max_learners: usize,
    /// Size of the loans a publisher starts with, bytes; a larger message
    /// grows the publisher's shared memory to the next power of two.
    /// Default 65536.
    pub initial_message_bytes: usize,
    /// Largest message on any channel, bytes; a larger one fails with
    /// [`TransportError::TooLarge`]. Default 67108864 (64 MiB).
    pub max_message_bytes: usize,
    /// Trajectory and control messages each subscriber buffers per
    /// publisher before that publisher waits. Default 8.
    pub subscriber_buffer: usize,
    /// How long a trajectory/control publish waits for the subscriber to
    /// make room before it fails with [`TransportError::Backpressure`], ms.
    /// Default 2000.
    pub publish_timeout_ms: u64,
}

impl Default for Iceoryx2Config {
    fn default() -> Self {
        Iceoryx2Config {
            prefix: "striker".into(),
            max_actors: 64,
            max_learners: 2,
            initial_message_bytes: 64 << 10,
            max_message_bytes: 64 << 20,
            subscriber_buffer: 8,
            publish_timeout_ms: 2000,
        }
    }
}

impl Iceoryx2Config {
    /// The publish timeout as a [`Duration`].
    pub fn publish_timeout(&self) -> Duration {
        Duration::from_millis(self.publish_timeout_ms)
    }

    /// Checks names and ranges; run after parsing and overrides.
    pub fn validate(&self) -> Result<(), TransportError> {
        let err = |key: &str, value: &dyn std::fmt::Display, reason: &str| {
            Err(TransportError::Setup {
                reason: format!("transport.iceoryx2.{key} = {value}: {reason}"),
            })
        };
        let p = &self.prefix;
        if p.is_empty()
            || p.len() > 64
            || !p.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-')
        {
            return err(
                "prefix",
                &format!("{p:?}"),
                "must be 1-64 ASCII letters, digits or '-'",
            );
        }
        for (key, value) in [
            ("max_actors", self.max_actors),
            ("max_learners", self.max_learners),
            ("initial_message_bytes", self.initial_message_bytes),
            ("subscriber_buffer", self.subscriber_buffer),
        ] {
            if value == 0 {
                return err(key, &value, "must be >= 1");
            }
        }
        if self.max_message_bytes < self.initial_message_bytes {
            return err(
                "max_message_bytes",
                &self.max_message_bytes,
                "must be >= initial_message_bytes",
            );
        }
        Ok(())
    }
}

/// Builds the transport `config.kind` names. An in-process transport is
/// shared by cloning the returned `Arc`; every call gives fresh channels.
pub fn open(config: &TransportConfig) -> Result<Arc<dyn Transport>, TransportError> {
    match config.kind {
        TransportKind::InProc => Ok(Arc::new(InProcTransport::new(config.inproc.clone())?)),
        #[cfg(feature = "iceoryx2")]
        TransportKind::Iceoryx2 => Ok(Arc::new(super::Iceoryx2Transport::open(
            config.iceoryx2.clone(),
        )?)),
        #[cfg(not(feature = "iceoryx2"))]
        TransportKind::Iceoryx2 => Err(TransportError::Setup {
            reason: "transport.kind = \"iceoryx2\": this build left out the `iceoryx2` feature"
                .into(),
        }),
        #[cfg(feature = "zenoh")]
        TransportKind::Zenoh => Ok(Arc::new(super::ZenohTransport::open(config.zenoh.clone())?)),
        #[cfg(not(feature = "zenoh"))]
        TransportKind::Zenoh => Err(TransportError::Setup {
            reason: "transport.kind = \"zenoh\": this build left out the `zenoh` feature".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_parse_from_an_empty_section_and_keys_override() {
        let c: TransportConfig = toml::from_str("").unwrap();
        assert_eq!(c, TransportConfig::default());
        assert_eq!(c.kind, TransportKind::InProc);
        let c: TransportConfig = toml::from_str(
            "kind = \"iceoryx2\"\n[iceoryx2]\nprefix = \"run7\"\npublish_timeout_ms = 50\n",
        )
        .unwrap();
        assert_eq!(c.kind, TransportKind::Iceoryx2);
        assert_eq!(c.iceoryx2.prefix, "run7");
        assert_eq!(c.iceoryx2.publish_timeout(), Duration::from_millis(50));
        assert_eq!(c.iceoryx2.max_actors, 64);
        assert!(toml::from_str::<TransportConfig>("[iceoryx2]\nprefx = \"x\"\n").is_err());
    }

    #[test]
    fn invalid_values_are_refused_by_name() {
        let bad = Iceoryx2Config {
            prefix: "a/b".into(),
            ..Default::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("transport.iceoryx2.prefix"), "{e}");
        let bad = Iceoryx2Config {
            subscriber_buffer: 0,
            ..Default::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("subscriber_buffer"), "{e}");
        assert!(Iceoryx2Config::default().validate().is_ok());
        let bad = InProcConfig {
            control_capacity: 0,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
    }

    #[cfg(feature = "zenoh")]
    #[test]
    fn zenoh_section_parses_and_open_builds_it() {
        let c: TransportConfig = toml::from_str(
            "kind = \"zenoh\"\n[zenoh]\nprefix = \"run7\"\npublish_timeout_ms = 50\n",
        )
        .unwrap();
        assert_eq!(c.kind, TransportKind::Zenoh);
        assert_eq!(c.zenoh.prefix, "run7");
        assert_eq!(c.zenoh.publish_timeout_ms, 50);
        assert!(c.zenoh.listen.is_empty());
        // Listens and connects nowhere: a session of its own.
        open(&c).unwrap();
        let bad = TransportConfig {
            kind: TransportKind::Zenoh,
            zenoh: super::super::zenoh::ZenohConfig {
                prefix: "a/*".into(),
                ..Default::default()
            },
            ..Default::default()
        };
        let e = open(&bad).err().unwrap().to_string();
        assert!(e.contains("transport.zenoh: prefix"), "{e}");
    }
}
