//! [`ZenohConfig`]: what a Striker service sets, validated, then turned into
//! a zenoh [`::zenoh::Config`] key by key ([`ZenohConfig::zenoh_config`]).
//!
//! The zenoh defaults that reach the LAN are all overridden: the listen list
//! is exactly [`ZenohConfig::listen`] (zenoh's peer default listens on every
//! interface), multicast and gossip scouting are off unless
//! [`ZenohConfig::scouting`] is set, and connecting fails after
//! [`ZenohConfig::connect_timeout_ms`] instead of retrying forever.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::acl::AclConfig;
use crate::transport::TransportError;

/// Zenoh's node role.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZenohMode {
    /// Talks to the nodes it connects to or accepts (the learner, or an
    /// actor connecting straight to the learner).
    #[default]
    Peer,
    /// Connects to one node (a peer or a router) that routes for it; cannot
    /// listen.
    Client,
}

/// TLS on every link: the listening side presents `cert`/`key`, the
/// connecting side checks it against `root_ca` (and, with `mtls`, presents
/// its own `cert`/`key`, which the listener checks against `root_ca`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TlsConfig {
    /// PEM file of the CA that signed the other side's certificate.
    /// Default: empty (must be set).
    pub root_ca: PathBuf,
    /// PEM certificate of this node. Required to listen, and to connect with
    /// `mtls`. Default: none.
    pub cert: Option<PathBuf>,
    /// PEM private key of `cert`. Default: none.
    pub key: Option<PathBuf>,
    /// Mutual TLS: a listener refuses connectors without a certificate
    /// signed by `root_ca`; a connector presents `cert`. Both sides must
    /// agree. Default: false.
    pub mtls: bool,
}

/// The Zenoh transport's configuration (the `[transport.zenoh]` table of a
/// service's config). Every field has a default; the defaults never listen
/// on a non-loopback address and never scout the LAN.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZenohConfig {
    /// Peer or client. Default: peer.
    pub mode: ZenohMode,
    /// Endpoints to listen on, e.g. `tcp/0.0.0.0:7447` or
    /// `tls/0.0.0.0:7447` (the learner). Default: none (listen nowhere).
    pub listen: Vec<String>,
    /// Endpoints to connect to, e.g. `tcp/learner-host:7447` (actors,
    /// `striker status`). Default: none.
    pub connect: Vec<String>,
    /// Multicast and gossip scouting (discover peers on the LAN). Default:
    /// false.
    pub scouting: bool,
    /// First chunk(s) of every key: `{prefix}/traj/{actor_id}`,
    /// `{prefix}/control/{actor_id}`, `{prefix}/policy`, `{prefix}/status`.
    /// Default: `striker`.
    pub prefix: String,
    /// How long [`crate::transport::Publisher::publish`] waits for room on a
    /// reliable channel before failing with
    /// [`TransportError::Backpressure`]. Default: 1000 ms.
    pub publish_timeout_ms: u64,
    /// How long opening a session may try to connect to `connect` before
    /// failing (zenoh `connect/timeout_ms` with `exit_on_failure`). Default:
    /// 5000 ms.
    pub connect_timeout_ms: u64,
    /// How long a message may stay blocked on a full link before zenoh
    /// declares the other side hung, closes the link (losing that message)
    /// and reconnects (zenoh `congestion_control/block/wait_before_close`,
    /// whose own default of 5 s would disconnect actors whenever the learner
    /// pauses draining). Default: 600000 ms (10 min).
    pub blocked_close_ms: u64,
    /// Messages a trajectory or control subscriber buffers before its
    /// sender blocks (backpressure). Default: 8.
    pub receive_queue: usize,
    /// Largest message in bytes; a larger publish fails with
    /// [`TransportError::TooLarge`], and the receiving side drops larger
    /// reassembled messages (zenoh `rx/max_message_size`). Both sides must
    /// agree. Default: 67108864 (64 MiB).
    pub max_message_bytes: usize,
    /// TLS on every link (then every endpoint must be `tls/...` and plain
    /// TCP is refused). Default: none (plain TCP).
    pub tls: Option<TlsConfig>,
    /// User name this node authenticates with when connecting. Default:
    /// none.
    pub user: Option<String>,
    /// Password of `user`. Default: none.
    pub password: Option<String>,
    /// File whose first line is the password of `user` (instead of
    /// `password`). Default: none.
    pub password_file: Option<PathBuf>,
    /// Listening side: a file of `user:password` lines; every connecting
    /// node must authenticate as one of them. Default: none (no user
    /// authentication).
    pub users_file: Option<PathBuf>,
    /// Listening side (the learner): who may publish and subscribe what.
    /// Default: none (no access control).
    pub acl: Option<AclConfig>,
    /// Raw zenoh configuration keys (`/`-separated paths of zenoh's
    /// `DEFAULT_CONFIG.json5`) set after everything above, for tuning this
    /// config does not name, e.g. `"transport/link/tx/batch_size" = 8192`.
    /// They can undo the safe defaults; set only what you mean. Default:
    /// none.
    pub extra: BTreeMap<String, Value>,
}

impl Default for ZenohConfig {
    fn default() -> Self {
        Self {
            mode: ZenohMode::Peer,
            listen: Vec::new(),
            connect: Vec::new(),
            scouting: false,
            prefix: "striker".to_string(),
            publish_timeout_ms: 1000,
            connect_timeout_ms: 5000,
            blocked_close_ms: 600_000,
            receive_queue: 8,
            max_message_bytes: 64 << 20,
            tls: None,
            user: None,
            password: None,
            password_file: None,
            users_file: None,
            acl: None,
            extra: BTreeMap::new(),
        }
    }
}

/// Passwords stay out of logs.
impl fmt::Debug for ZenohConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ZenohConfig")
            .field("mode", &self.mode)
            .field("listen", &self.listen)
            .field("connect", &self.connect)
            .field("scouting", &self.scouting)
            .field("prefix", &self.prefix)
            .field("publish_timeout_ms", &self.publish_timeout_ms)
            .field("connect_timeout_ms", &self.connect_timeout_ms)
            .field("blocked_close_ms", &self.blocked_close_ms)
            .field("receive_queue", &self.receive_queue)
            .field("max_message_bytes", &self.max_message_bytes)
            .field("tls", &self.tls)
            .field("user", &self.user)
            .field("password", &self.password.as_ref().map(|_| "<redacted>"))
            .field("password_file", &self.password_file)
            .field("users_file", &self.users_file)
            .field("acl", &self.acl)
            // Values may hold secrets.
            .field("extra", &self.extra.keys().collect::<Vec<_>>())
            .finish()
    }
}

pub(crate) fn config_error(reason: impl Into<String>) -> TransportError {
    TransportError::Setup {
        reason: format!("transport.zenoh: {}", reason.into()),
    }
}

impl ZenohConfig {
    /// Checks the fields against each other; [`Self::zenoh_config`] calls
    /// it.
    pub fn validate(&self) -> Result<(), TransportError> {
        validate_prefix(&self.prefix)?;
        if self.receive_queue == 0 {
            return Err(config_error("receive_queue must be at least 1, got 0"));
        }
        if self.max_message_bytes == 0 {
            return Err(config_error("max_message_bytes must be at least 1, got 0"));
        }
        if self.blocked_close_ms > i64::MAX as u64 / 1000 {
            return Err(config_error(format!(
                "blocked_close_ms {} is out of range",
                self.blocked_close_ms
            )));
        }
        if self.mode == ZenohMode::Client {
            if self.connect.is_empty() && !self.scouting {
                return Err(config_error(
                    "client mode needs a connect endpoint (or scouting)",
                ));
            }
            if !self.listen.is_empty() {
                return Err(config_error(format!(
                    "client mode cannot listen, got listen {:?}",
                    self.listen
                )));
            }
        }
        let endpoints = self.listen.iter().chain(&self.connect);
        match &self.tls {
            Some(tls) => {
                if let Some(e) = endpoints.clone().find(|e| !e.starts_with("tls/")) {
                    return Err(config_error(format!(
                        "tls is configured, so every endpoint must be tls/..., got `{e}`"
                    )));
                }
                require_file("tls.root_ca", &tls.root_ca)?;
                match (&tls.cert, &tls.key) {
                    (Some(c), Some(k)) => {
                        require_file("tls.cert", c)?;
                        require_file("tls.key", k)?;
                    }
                    (None, None) => {
                        if !self.listen.is_empty() {
                            return Err(config_error(
                                "listening with tls needs tls.cert and tls.key",
                            ));
                        }
                        if tls.mtls {
                            return Err(config_error("tls.mtls needs tls.cert and tls.key"));
                        }
                    }
                    _ => return Err(config_error("tls.cert and tls.key go together")),
                }
            }
            None => {
                if let Some(e) = endpoints.clone().find(|e| e.starts_with("tls/")) {
                    return Err(config_error(format!(
                        "endpoint `{e}` is tls/... but no [tls] section is configured"
                    )));
                }
            }
        }
        if self.password.is_some() && self.password_file.is_some() {
            return Err(config_error("set password or password_file, not both"));
        }
        let has_password = self.password.is_some() || self.password_file.is_some();
        if has_password != self.user.is_some() {
            return Err(config_error(
                "user and password (or password_file) go together",
            ));
        }
        if let Some(p) = &self.password_file {
            require_file("password_file", p)?;
        }
        if let Some(p) = &self.users_file {
            require_file("users_file", p)?;
        }
        if let Some(acl) = &self.acl {
            acl.validate()?;
            if acl.identity == super::acl::AclIdentity::Username && self.users_file.is_none() {
                return Err(config_error(
                    "acl by username needs users_file (otherwise no peer has a user name)",
                ));
            }
            if acl.identity == super::acl::AclIdentity::CertCommonName
                && !self.tls.as_ref().is_some_and(|t| t.mtls)
            {
                return Err(config_error(
                    "acl by certificate common name needs tls with mtls",
                ));
            }
        }
        Ok(())
    }

    /// The zenoh configuration this stands for: zenoh's defaults with every
    /// key Striker cares about set explicitly.
    pub fn zenoh_config(&self) -> Result<::zenoh::Config, TransportError> {
        self.validate()?;
        let mode = match self.mode {
            ZenohMode::Peer => "peer",
            ZenohMode::Client => "client",
        };
        let mut entries: Vec<(&str, Value)> = vec![
            ("mode", json!(mode)),
            ("listen/endpoints", json!(self.listen)),
            ("connect/endpoints", json!(self.connect)),
            ("connect/timeout_ms", json!(self.connect_timeout_ms)),
            ("connect/exit_on_failure", json!(true)),
            ("scouting/multicast/enabled", json!(self.scouting)),
            ("scouting/gossip/enabled", json!(self.scouting)),
            (
                "transport/link/tx/queue/congestion_control/block/wait_before_close",
                json!(self.blocked_close_ms * 1000),
            ),
            (
                "transport/link/rx/max_message_size",
                json!(self.max_message_bytes),
            ),
        ];
        if let Some(tls) = &self.tls {
            entries.push(("transport/link/protocols", json!(["tls"])));
            entries.push((
                "transport/link/tls/root_ca_certificate",
                json!(path_str(&tls.root_ca)),
            ));
            if let (Some(cert), Some(key)) = (&tls.cert, &tls.key) {
                for (k, v) in [
                    ("transport/link/tls/listen_certificate", cert),
                    ("transport/link/tls/listen_private_key", key),
                    ("transport/link/tls/connect_certificate", cert),
                    ("transport/link/tls/connect_private_key", key),
                ] {
                    entries.push((k, json!(path_str(v))));
                }
            }
            entries.push(("transport/link/tls/enable_mtls", json!(tls.mtls)));
        }
        if let Some(user) = &self.user {
            let password = match (&self.password, &self.password_file) {
                (Some(p), _) => p.clone(),
                (None, Some(f)) => read_password(f)?,
                (None, None) => unreachable!("validate checks user and password go together"),
            };
            entries.push(("transport/auth/usrpwd/user", json!(user)));
            entries.push(("transport/auth/usrpwd/password", json!(password)));
        }
        if let Some(f) = &self.users_file {
            entries.push(("transport/auth/usrpwd/dictionary_file", json!(path_str(f))));
        }
        if let Some(acl) = &self.acl {
            entries.push(("access_control", acl.zenoh_json(&self.prefix)));
        }
        let extra = self.extra.iter().map(|(k, v)| (k.as_str(), v.clone()));
        let mut config = ::zenoh::Config::default();
        for (key, value) in entries.into_iter().chain(extra) {
            let text = value.to_string();
            config.insert_json5(key, &text).map_err(|e| {
                // Values may hold a password: name the key only.
                config_error(format!("zenoh refused `{key}`: {e}"))
            })?;
        }
        Ok(config)
    }
}

fn validate_prefix(prefix: &str) -> Result<(), TransportError> {
    let bad = prefix.is_empty()
        || prefix.split('/').any(str::is_empty)
        || prefix.contains(['*', '$', '?', '#']);
    if bad {
        return Err(config_error(format!(
            "prefix `{prefix}` must be non-empty '/'-separated chunks without * $ ? #"
        )));
    }
    Ok(())
}

fn require_file(what: &str, path: &Path) -> Result<(), TransportError> {
    if path.is_file() {
        Ok(())
    } else {
        Err(config_error(format!(
            "{what} `{}` is not a readable file",
            path.display()
        )))
    }
}

fn path_str(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

fn read_password(path: &Path) -> Result<String, TransportError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| config_error(format!("password_file `{}`: {e}", path.display())))?;
    let line = text.lines().next().unwrap_or("").trim();
    if line.is_empty() {
        return Err(config_error(format!(
            "password_file `{}` is empty",
            path.display()
        )));
    }
    Ok(line.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(c: &::zenoh::Config, key: &str) -> serde_json::Value {
        serde_json::from_str(&c.get_json(key).unwrap()).unwrap()
    }

    #[test]
    fn defaults_listen_nowhere_and_do_not_scout() {
        let c = ZenohConfig::default().zenoh_config().unwrap();
        assert_eq!(get(&c, "listen/endpoints"), json!([]));
        assert_eq!(get(&c, "connect/endpoints"), json!([]));
        assert_eq!(get(&c, "scouting/multicast/enabled"), json!(false));
        assert_eq!(get(&c, "scouting/gossip/enabled"), json!(false));
        assert_eq!(get(&c, "mode"), json!("peer"));
        assert_eq!(get(&c, "connect/exit_on_failure"), json!(true));
        assert_eq!(get(&c, "connect/timeout_ms"), json!(5000));
    }

    #[test]
    fn config_round_trips_through_toml_with_defaults() {
        let c: ZenohConfig = toml::from_str("listen = [\"tcp/127.0.0.1:7447\"]").unwrap();
        assert_eq!(c.listen, ["tcp/127.0.0.1:7447"]);
        assert_eq!(c.prefix, "striker");
        let back: ZenohConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn inconsistent_configs_are_refused_with_the_reason() {
        let bad = [
            ZenohConfig {
                prefix: "a/*".into(),
                ..Default::default()
            },
            ZenohConfig {
                mode: ZenohMode::Client,
                ..Default::default()
            },
            ZenohConfig {
                listen: vec!["tls/127.0.0.1:1".into()],
                ..Default::default()
            },
            ZenohConfig {
                user: Some("a".into()),
                ..Default::default()
            },
            ZenohConfig {
                receive_queue: 0,
                ..Default::default()
            },
        ];
        for c in bad {
            let e = c.zenoh_config().unwrap_err().to_string();
            assert!(e.contains("transport.zenoh: "), "{e}");
        }
    }

    #[test]
    fn extra_keys_are_applied_last() {
        let c = ZenohConfig {
            extra: [
                ("transport/link/tx/batch_size".to_string(), json!(8192)),
                ("scouting/gossip/enabled".to_string(), json!(true)),
            ]
            .into(),
            ..Default::default()
        };
        let z = c.zenoh_config().unwrap();
        assert_eq!(get(&z, "transport/link/tx/batch_size"), json!(8192));
        assert_eq!(get(&z, "scouting/gossip/enabled"), json!(true));
        let bad = ZenohConfig {
            extra: [("no/such/key".to_string(), json!(1))].into(),
            ..Default::default()
        };
        assert!(
            bad.zenoh_config()
                .unwrap_err()
                .to_string()
                .contains("no/such/key")
        );
    }

    #[test]
    fn debug_redacts_the_password() {
        let c = ZenohConfig {
            user: Some("actor-1".into()),
            password: Some("hunter2".into()),
            ..Default::default()
        };
        let s = format!("{c:?}");
        assert!(!s.contains("hunter2") && s.contains("redacted"), "{s}");
    }
}
