//! A throwaway PKI made with the `openssl` CLI, for the Zenoh TLS tests of
//! striker-proto and of the CLI (`tests/zenoh_security_cli.rs` includes
//! this file by path).

use std::path::{Path, PathBuf};
use std::process::Command;

/// A throwaway PKI: a CA, the learner's certificate (SAN localhost and
/// 127.0.0.1), client certificates by common name, and one client
/// certificate from an unrelated CA.
pub struct Pki {
    pub dir: tempfile::TempDir,
}

fn openssl(dir: &Path, args: &[&str]) {
    let out = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run openssl (is it installed?)");
    assert!(
        out.status.success(),
        "openssl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

impl Pki {
    pub fn new(clients: &[&str]) -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        for ca in ["ca", "rogue-ca"] {
            openssl(
                d,
                &[
                    "req",
                    "-x509",
                    "-newkey",
                    "rsa:2048",
                    "-nodes",
                    "-days",
                    "2",
                    "-subj",
                    &format!("/CN={ca}"),
                    "-keyout",
                    &format!("{ca}.key"),
                    "-out",
                    &format!("{ca}.pem"),
                ],
            );
        }
        std::fs::write(
            d.join("learner.ext"),
            "subjectAltName=DNS:localhost,IP:127.0.0.1\n",
        )
        .unwrap();
        // Extensions make v3 certificates (webpki refuses v1 ones).
        std::fs::write(
            d.join("client.ext"),
            "basicConstraints=CA:FALSE\nextendedKeyUsage=clientAuth\n",
        )
        .unwrap();
        let sign = |name: &str, ca: &str, ext: &str| {
            openssl(
                d,
                &[
                    "req",
                    "-newkey",
                    "rsa:2048",
                    "-nodes",
                    "-subj",
                    &format!("/CN={name}"),
                    "-keyout",
                    &format!("{name}.key"),
                    "-out",
                    &format!("{name}.csr"),
                ],
            );
            let args = [
                "x509",
                "-req",
                "-in",
                &format!("{name}.csr"),
                "-CA",
                &format!("{ca}.pem"),
                "-CAkey",
                &format!("{ca}.key"),
                "-CAcreateserial",
                "-days",
                "2",
                "-out",
                &format!("{name}.pem"),
                "-extfile",
                ext,
            ];
            openssl(d, &args);
        };
        sign("learner", "ca", "learner.ext");
        for c in clients {
            sign(c, "ca", "client.ext");
        }
        sign("rogue", "rogue-ca", "client.ext");
        Self { dir }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Writes `user:password` lines to `users.txt` and returns its path.
    pub fn users_file(&self, users: &[(&str, &str)]) -> PathBuf {
        let text: String = users.iter().map(|(u, p)| format!("{u}:{p}\n")).collect();
        let p = self.path("users.txt");
        std::fs::write(&p, text).unwrap();
        p
    }
}
