//! A league in a test folder: a store with scripted participants, a
//! tournament manifest, and `league serve` / `league actor` processes on
//! a loopback endpoint and key prefix of their own.

use super::{ChildGuard, free_port, spawn_striker, unique_prefix, wait_for};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Duration;

/// Runs `striker args...` to its end.
pub fn striker(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_striker"))
        .args(args)
        .output()
        .expect("run striker")
}

/// Runs `striker args...`, which must succeed, and parses its stdout as JSON.
pub fn striker_json(args: &[&str]) -> serde_json::Value {
    let out = striker(args);
    assert!(
        out.status.success(),
        "striker {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

pub struct TestLeague {
    pub dir: PathBuf,
    pub db: PathBuf,
    pub manifest: PathBuf,
    pub endpoint: String,
    pub prefix: String,
}

impl TestLeague {
    /// Registers `participants` (name, scripted spec) in `dir/league.db`
    /// and writes `manifest` to `dir/tournament.toml`.
    pub fn new(dir: &Path, participants: &[(&str, &str)], manifest: &str, name: &str) -> Self {
        let db = dir.join("league.db");
        for (p, spec) in participants {
            let out = striker(&[
                "league",
                "add",
                "--db",
                db.to_str().unwrap(),
                p,
                "--scripted",
                spec,
            ]);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let file = dir.join("tournament.toml");
        std::fs::write(&file, manifest).unwrap();
        TestLeague {
            dir: dir.to_path_buf(),
            db,
            manifest: file,
            endpoint: format!("tcp/127.0.0.1:{}", free_port()),
            prefix: unique_prefix(name),
        }
    }

    pub fn db_str(&self) -> &str {
        self.db.to_str().unwrap()
    }

    /// `striker league serve` of the tournament, with `extra` flags.
    pub fn server(&self, name: &str, extra: &[&str]) -> ChildGuard {
        let mut args = vec![
            "league",
            "serve",
            "--db",
            self.db_str(),
            "--tournament",
            self.manifest.to_str().unwrap(),
            "--listen",
            &self.endpoint,
            "--prefix",
            &self.prefix,
        ];
        args.extend_from_slice(extra);
        spawn_striker(&self.dir, name, &args)
    }

    /// `striker league actor --name NAME` of this league.
    pub fn actor(&self, name: &str) -> ChildGuard {
        spawn_striker(
            &self.dir,
            name,
            &[
                "league",
                "actor",
                "--connect",
                &self.endpoint,
                "--prefix",
                &self.prefix,
                "--name",
                name,
            ],
        )
    }
}

/// A client session of the test, to the server at `endpoint`.
pub fn client(endpoint: &str, prefix: &str) -> striker_proto::transport::zenoh::ZenohTransport {
    use striker_proto::transport::zenoh::{ZenohConfig, ZenohTransport};
    let z = ZenohConfig {
        connect: vec![endpoint.to_string()],
        prefix: prefix.to_string(),
        ..ZenohConfig::default()
    };
    wait_for(
        "a session to the server",
        Duration::from_secs(30),
        String::new,
        || ZenohTransport::open(z.clone()).ok(),
    )
}

pub fn ask(
    t: &striker_proto::transport::zenoh::ZenohTransport,
    key: &str,
    body: Vec<u8>,
) -> serde_json::Value {
    let bytes = wait_for(
        &format!("a reply on {key}"),
        Duration::from_secs(30),
        String::new,
        || {
            t.request(key, body.clone(), Duration::from_secs(5))
                .ok()
                .flatten()
        },
    );
    serde_json::from_slice(&bytes).expect("replies are JSON")
}
